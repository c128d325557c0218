# RMR developer commands. Each target works on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test fuzz bench vsix clean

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

fuzz: $(STAMP)
	RMR_FUZZ=1 $(BIN)/python -m pytest -m fuzz -p no:cacheprovider

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

# The VS Code extension, bundled by esbuild, packaged by @vscode/vsce (both from npm):
# editors/vscode/rmr-lang-VERSION.vsix
vsix:
	cd editors/vscode && { [ -d node_modules ] || npm ci --no-audit --no-fund; } && npm run --silent package

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
