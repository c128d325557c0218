# RMR developer commands. Each target works on a fresh clone.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test fuzz fuzz-c firmware bench clean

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

# FUZZ_SECONDS: how long the libFuzzer campaign over the C loader, verifier
# and VM runs (rmr/vm/c/fuzz; needs clang); crashes land in build/fuzz/crashes.
FUZZ_SECONDS ?= 3600

fuzz: $(STAMP)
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

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .hypothesis
