"""The chapter-4 experiments without the CLI: same as `rmr experiment NAME`.

    python bench/formation_experiments.py [fig4.4|formation|fm|natives|all] [--out DIR] [--quick]
"""

from __future__ import annotations

import sys

from rmr.cli.experiment_cmd import experiment

if __name__ == "__main__":
    experiment.main(args=sys.argv[1:] or ["all"], prog_name="formation_experiments")
