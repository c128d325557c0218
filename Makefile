# RMR developer commands. Each target works on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test fuzz fuzz-props bench docs docs-all vsix clean
FUZZ_SECONDS ?= 3600

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m rmr.cli.demo

test: $(STAMP)
	$(BIN)/python -m pytest

# Every fuzzer under tests/fuzz for FUZZ_SECONDS each (findings are saved
# under tests/fuzz/crashes/), then the long hypothesis profiles.
fuzz: $(STAMP)
	$(BIN)/python -m tests.fuzz --seconds $(FUZZ_SECONDS)
	$(MAKE) fuzz-props

fuzz-props: $(STAMP)
	RMR_FUZZ=1 $(BIN)/python -m pytest -m fuzz -p no:cacheprovider

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

# measured blocks in README.md and docs/ (bench/docblocks.py): quick ones, or all
docs: $(STAMP)
	$(BIN)/python bench/docblocks.py

docs-all: $(STAMP)
	$(BIN)/python bench/docblocks.py --all

# The VS Code extension, bundled by esbuild, packaged by @vscode/vsce (both from npm):
# editors/vscode/rmr-lang-VERSION.vsix
vsix:
	cd editors/vscode && { [ -d node_modules ] || npm ci --no-audit --no-fund; } && npm run --silent package

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
