# Two entry points a fresh machine needs: `make LINKS=7` and `make test`.
# Both create .venv and install the package from pyproject.toml on first use.
LINKS ?= 7
MODEL ?=
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
MODEL_ARGS := $(if $(MODEL),--model "$(MODEL)",--links "$(LINKS)")

.PHONY: all run generate test clean

all: run

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e .
	touch $@

$(BIN)/.installed-test: $(BIN)/.installed
	$(BIN)/pip install --quiet -e ".[test,plots]"
	touch $@

# Generate the C for the model, build the harness and run the paper's case.
run: $(BIN)/.installed
	$(BIN)/planar-codegen simulate $(MODEL_ARGS) --out generated_c --build build

generate: $(BIN)/.installed
	$(BIN)/planar-codegen generate $(MODEL_ARGS) --out generated_c

test: $(BIN)/.installed-test firmware-deps
	$(BIN)/python -m pytest -q

clean:
	rm -rf build

# --- Firmware (issue 4): Cortex-M4F cross-build and the on-target self-test under QEMU ---
# The toolchain is Debian's; firmware-deps installs whatever is missing (idempotent: it does
# nothing when arm-none-eabi-gcc with newlib's hard-float libm, qemu-system-arm and clang
# are all there). `make test` depends on it, so CI on a fresh machine gets them too.
.PHONY: firmware firmware-test firmware-deps
SUDO := $(if $(filter 0,$(shell id -u)),,sudo)
FIRMWARE_OUT ?= build/firmware
FIRMWARE_PACKAGES := gcc-arm-none-eabi binutils-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm clang
FIRMWARE_CPU := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard

firmware-deps:
	@if command -v arm-none-eabi-gcc >/dev/null 2>&1 && command -v qemu-system-arm >/dev/null 2>&1 \
	    && command -v clang >/dev/null 2>&1 \
	    && [ -f "$$(arm-none-eabi-gcc $(FIRMWARE_CPU) -print-file-name=libm.a)" ]; then \
	  echo "firmware-deps: arm-none-eabi-gcc, newlib, qemu-system-arm and clang are installed"; \
	else \
	  $(SUDO) apt-get update && $(SUDO) env DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y --no-install-recommends $(FIRMWARE_PACKAGES); \
	fi

# Cross-compile the float firmware set at -O2 and -Os; print sizes and stack; check symbols,
# static data and the size targets.
firmware: $(BIN)/.installed firmware-deps
	$(BIN)/python -m generator.firmware build $(MODEL_ARGS) --out $(FIRMWARE_OUT)

# Link the firmware set and <prefix>_selftest.c into an mps2-an386 image and run it on
# qemu-system-arm with semihosting; fails unless the self-test returns 0.
firmware-test: $(BIN)/.installed-test firmware-deps
	$(BIN)/python -m generator.firmware test $(MODEL_ARGS) --opt O2 Os --out $(FIRMWARE_OUT)

# --- Benchmark (issue 6): generated C vs Pinocchio's C++ RNEA/ABA/CRBA and MuJoCo's C RK4 ---
# Not a test: prints markdown tables and writes build/bench/results.{md,json} (bench/README.md).
# By default both flag sets, -O2 and -O3 -march=native, each for the generated C and Pinocchio
# alike, in interleaved rounds; BENCH_CFLAGS="..." times that one flag set instead.
# BENCH_ARGS are passed to bench/run_bench.py (e.g. "--ns 7,30 --gen-ns '' --rounds 3").
# The `bench` extra brings the Eigen headers that Pinocchio's C++ API needs (cmeel-eigen).
.PHONY: bench
BENCH_CFLAGS ?=
BENCH_ARGS ?=

$(BIN)/.installed-bench: $(BIN)/.installed-test pyproject.toml
	$(BIN)/pip install --quiet -e ".[test,bench]"
	touch $@

bench: $(BIN)/.installed-bench
	$(BIN)/python bench/run_bench.py --out build/bench $(if $(strip $(BENCH_CFLAGS)),--cflags="$(BENCH_CFLAGS)") $(BENCH_ARGS)

# --- Compare, reference data and the paper's figures (issue 3) ---
# `make compare LINKS=7` (or MODEL=...): the generated C against Pinocchio and MuJoCo on
# COMPARE_STATES seeded random states, and the paper case three ways; prints the table, writes
# build/<name>_compare.json, and fails when any error is over its tolerance. COMPARE_ARGS go to
# `planar-codegen compare` (e.g. "--seed 3", "--precision float", "--no-trajectory").
# `make plots LINKS=7`: the paper's Figures 2-4 as build/<name>_*.png (matplotlib, the `plots` extra).
# `make reference-data`: rewrite tests/data from the engines (never from the generated code).
.PHONY: compare plots reference-data
COMPARE_STATES ?= 1000
COMPARE_ARGS ?=

$(BIN)/.installed-plots: $(BIN)/.installed pyproject.toml
	$(BIN)/pip install --quiet -e ".[plots]"
	touch $@

compare: $(BIN)/.installed-test
	$(BIN)/planar-codegen compare $(MODEL_ARGS) --states $(COMPARE_STATES) --build build $(COMPARE_ARGS)

plots: $(BIN)/.installed-plots
	$(BIN)/planar-codegen plots $(MODEL_ARGS) --build build

reference-data: $(BIN)/.installed-test
	$(BIN)/python -m generator.reference_data --out tests/data
