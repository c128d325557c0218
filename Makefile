# RMR developer commands. Each target works on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test fuzz fuzz-props fuzz-c firmware bench docs docs-all vsix clean
# FUZZ_SECONDS: how long each fuzzer runs (tests/fuzz, and the libFuzzer
# campaign over the C loader, verifier and VM in rmr/vm/c/fuzz; needs clang)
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
# under tests/fuzz/crashes/), then the long hypothesis profiles and the
# C campaign (crashes in build/fuzz/crashes).
fuzz: $(STAMP)
	$(BIN)/python -m tests.fuzz --seconds $(FUZZ_SECONDS)
	$(MAKE) fuzz-props

fuzz-props: $(STAMP)
	RMR_FUZZ=1 $(BIN)/python -m pytest -m fuzz -p no:cacheprovider
	$(MAKE) fuzz-c

fuzz-c: $(STAMP)
	$(BIN)/python rmr/vm/c/fuzz/campaign.py --seconds $(FUZZ_SECONDS)

# One robot's firmware cross-built for a Cortex-M3 and an ATmega328P, with
# the size table per target (docs/firmware.md); FIRMWARE_PROGRAM to change it.
FIRMWARE_PROGRAM ?= samples/s_to_t_moveto.rmr

firmware: $(STAMP)
	$(BIN)/rmr firmware size $(FIRMWARE_PROGRAM) --mcu cortex-m3
	$(BIN)/rmr firmware size $(FIRMWARE_PROGRAM) --mcu atmega328p
	$(BIN)/rmr firmware run $(FIRMWARE_PROGRAM) --mcu cortex-m3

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
