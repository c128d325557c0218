"""`rmr experiment NAME`: the chapter-4 experiments (rmr/formation/experiments.py)."""

from __future__ import annotations

from pathlib import Path

import click

from rmr.cli.base import FilePath


@click.command("experiment")
@click.argument("name", type=click.Choice(["fig4.4", "formation", "fm", "natives", "all"]))
@click.option("--out", "out", type=FilePath(file_okay=False, path_type=Path),
              default=Path("out/experiments"), show_default=True,
              help="Directory for the CSV files and PNG plots.")
@click.option("--quick", is_flag=True, help="Smaller sizes and fewer seeds.")
@click.option("--workers", type=int, default=2, show_default=True,
              help="Worker processes for the sweep.")
@click.option("--cluster", default=None, metavar="ADDRESS",
              help="Run the sweep's independent runs on this dask.distributed scheduler "
                   "(e.g. tcp://10.0.0.5:8786) instead of a local process pool.")
@click.option("--markdown", is_flag=True,
              help="Print the experiment's table(s) of docs/formation.md instead of the paths.")
@click.option("--table", "part", type=click.Choice(["a", "b"]), default=None,
              help="With --markdown and fig4.4: only table (a) DT vs UDG or (b) CV vs AR.")
def experiment(name: str, out: Path, quick: bool, workers: int, cluster: str | None,
               markdown: bool, part: str | None):
    """Run an experiment of thesis chapter 4 and write NAME.csv and NAME.png.

    fig4.4: hull messages, Gabriel (DT) vs unit-disk (UDG) network, hull
    merging (CV) vs all-robots relay (AR). formation: the uniform circle
    pipeline over seeds and sizes. fm: Flajolet-Martin accuracy against
    Theorem 4.3.1. natives: the native form_circle on the physical world.
    The progress bar goes to stderr."""
    from rmr.formation.experiments import (EXPERIMENTS, ClusterError, MissingPlotting,
                                           run_experiment)
    names = EXPERIMENTS if name == "all" else (name,)
    for each in names:
        try:
            figure = run_experiment(each, out, quick=quick, workers=workers, cluster=cluster)
        except (MissingPlotting, ClusterError) as e:
            raise click.ClickException(str(e)) from None
        if markdown:
            from rmr.formation import tables
            rows = tables.read_rows(out / f"{each}.csv")
            text = (tables.fig44(rows, part) if each == "fig4.4" and part
                    else tables.markdown(each, out))
            click.echo(text + ("\n" if each != names[-1] else ""))
        else:
            click.echo(f"{each}: {out / (each + '.csv')}, {figure}")
