# Two entry points a fresh machine needs: `make LINKS=7` and `make test` (`make help` lists
# every target). Both create .venv and install the package from pyproject.toml on first use.
LINKS ?= 7
MODEL ?=
# The simulated case of run, compare and plots: the paper's (20 N m, 1 Hz) unless given.
AMPLITUDE ?=
FREQUENCY ?=
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# Every install into .venv resolves to the locked versions of constraints.txt (`make lock`).
PIP_INSTALL := $(BIN)/pip install --quiet -c constraints.txt
# A URDF's chain or tree and any model's gravity and C prefix: BASE=link TIP=link
# LOCK=joint[=value],... MIMIC=independent FLOATING=1 (--floating-base: a free joint carries
# the base link) CONTACTS=link[:3d|6d],... (--contacts: contact_dynamics and contact_impulse)
# GRAVITY=gx,gy,gz NAME=prefix.
BASE ?=
TIP ?=
LOCK ?=
MIMIC ?=
FLOATING ?=
CONTACTS ?=
GRAVITY ?=
NAME ?=
MODEL_ARGS := $(if $(MODEL),--model "$(MODEL)",--links "$(LINKS)") $(if $(BASE),--base "$(BASE)") \
              $(if $(TIP),--tip "$(TIP)") $(if $(LOCK),--lock "$(LOCK)") $(if $(MIMIC),--mimic "$(MIMIC)") \
              $(if $(FLOATING),--floating-base) $(if $(CONTACTS),--contacts "$(CONTACTS)") $(if $(GRAVITY),--gravity "$(GRAVITY)") $(if $(NAME),--name "$(NAME)")
CASE_ARGS := $(if $(AMPLITUDE),--amplitude "$(AMPLITUDE)") $(if $(FREQUENCY),--frequency "$(FREQUENCY)")
# One worker per core (a test file's tests stay on one worker, sharing its compiled models),
# a line per test as it ends (-v), the 25 slowest tests and the duration.
PYTEST_ARGS ?= -n auto --dist loadfile --durations=25 -rfE -v
# The test tiers are tests/<tier>/ (README "Tests"): unit (pure Python, no compiler), generated
# (the generated C compiled and checked), reference (against Pinocchio, MuJoCo and tests/data),
# paper (the paper's formulation and claims), system (CLI, docs, packaging, firmware, examples).
# TIERS="unit paper" (or unit,paper) makes `make test` and `make check` run those tiers only.
TIERS ?=
comma := ,
TEST_PATHS := $(if $(strip $(TIERS)),$(addprefix tests/,$(subst $(comma), ,$(TIERS))))
# make check: the unit, generated and paper tiers whole, the other tiers' tests not marked slow.
CHECK_MARKS := unit or generated or paper or not slow

.PHONY: all help run generate test check unit clean robots lock docs docs-accuracy bench-docs bench-throughput

# setuptools reports every editable install with a warning (the "Editable installation."
# banner), which pip shows even with --quiet; --config-settings editable_mode=strict or
# compat only trade it for another warning (measured: pip 26.3, setuptools 84.2). The
# filter drops that one message and nothing else.
PIP_EDITABLE := PYTHONWARNINGS="ignore:Editable installation:UserWarning" $(PIP_INSTALL) -e

all: run

help:
	@echo "make [run] LINKS=N | MODEL=FILE   generate generated_c/<name>.{h,c}, build the harness, run the default case"
	@echo "                                  (MODEL: planar or DH TOML, URDF or xacro, URDF overlay, MJCF, or erd:PATH,"
	@echo "                                  a URDF of example-robot-data; with BASE= TIP= LOCK= MIMIC= FLOATING=1"
	@echo "                                  CONTACTS= GRAVITY= NAME=)"
	@echo "make robots                      install example-robot-data and print where its URDFs are: the Panda of"
	@echo "                                  models/panda_overlay.toml, the UR5 (MODEL=erd:ur_description/urdf/ur5_robot.urdf"
	@echo "                                  TIP=tool0), the Kinova and others"
	@echo "make generate LINKS=N | MODEL=F  generate the C files only"
	@echo "make check                       the everyday tests: the unit, generated and paper tiers and the other"
	@echo "                                  tiers' tests not marked slow (no firmware, QEMU or wheel tests, no apt)"
	@echo "make test                        the full suite, as CI runs it (installs the firmware tools with apt first)"
	@echo "make unit                        the unit tier (tests/unit: pure Python, seconds)"
	@echo "TIERS=unit,generated,reference,paper,system  the tiers make test and make check run (default: all)"
	@echo "make compare LINKS=N | MODEL=F   the generated C against Pinocchio and MuJoCo (COMPARE_STATES, COMPARE_ARGS)"
	@echo "make plots LINKS=N | MODEL=F     the paper's Figures 2-4 as build/<name>_*.png (a URDF or DH"
	@echo "                                  model: joint angles, velocities and the tip's path in 3-D)"
	@echo "make firmware LINKS=N | MODEL=F  cross-build the float set for Cortex-M4F: sizes, stack, contract checks"
	@echo "                                  (a URDF with BASE= TIP= LOCK= MIMIC= FLOATING=1 CONTACTS= GRAVITY= NAME="
	@echo "                                  as for make run)"
	@echo "make firmware-test LINKS=N | MODEL=F  the on-target self-test on QEMU (mps2-an386)"
	@echo "make firmware-deps               install arm-none-eabi-gcc, newlib, QEMU and clang with apt"
	@echo "make bench                       time the generated C against Pinocchio and MuJoCo (BENCH_CFLAGS, BENCH_ARGS)"
	@echo "make bench-throughput            batches and rollouts: scalar, vector, threads vs Pinocchio's and MuJoCo's parallel ones"
	@echo "make bench-docs                  adopt build/bench/results.json as docs/benchmarks.json, re-render the docs"
	@echo "make docs                        re-render README.md's and docs/benchmarks.md's generated blocks"
	@echo "make docs-accuracy               run compare for the paper's arm and the Panda, re-render the README's errors"
	@echo "make reference-data              rewrite tests/data from the engines"
	@echo "make clean                       remove build/"
	@echo "AMPLITUDE=N_m FREQUENCY=Hz change the simulated torque of run, compare and plots."

$(BIN)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PIP_INSTALL) --upgrade pip
	@# the distribution's name before 0.2.0, in a .venv made by then
	$(BIN)/pip uninstall --quiet -y planar-dynamics-codegen 2>/dev/null || true
	$(PIP_EDITABLE) .
	touch $@

# example-robot-data's URDFs (models/panda_overlay.toml's erd: path), 414 MB on disk; also in [test].
# MODEL=erd:<path> names a file in it; the last line says where it is.
robots: $(BIN)/.installed
	$(PIP_EDITABLE) ".[robots]"
	@$(BIN)/python -c "from generator.model.robots import where_robots_are; print(where_robots_are())"

$(BIN)/.installed-test: $(BIN)/.installed
	$(PIP_EDITABLE) ".[test,plots]"
	touch $@

# Generate the C for the model, build the harness and run the paper's case.
run: $(BIN)/.installed
	$(BIN)/robot-codegen simulate $(MODEL_ARGS) $(CASE_ARGS) --out generated_c --build build

generate: $(BIN)/.installed
	$(BIN)/robot-codegen generate $(MODEL_ARGS) --out generated_c

# Everything, as CI runs it (.ci/run); tests marked slow (firmware, QEMU, sanitizers, the
# compare sweep, the wheel) included.
test: $(BIN)/.installed-test firmware-deps
	$(BIN)/python -m pytest $(PYTEST_ARGS) $(TEST_PATHS)

# The everyday subset (CHECK_MARKS); needs no apt packages.
check: $(BIN)/.installed-test
	$(BIN)/python -m pytest -m "$(CHECK_MARKS)" $(PYTEST_ARGS) $(TEST_PATHS)

# The unit tier alone, in one process (seconds: no compiler, no workers to start).
unit: $(BIN)/.installed-test
	$(BIN)/python -m pytest $(PYTEST_ARGS) -n 0 tests/unit

clean:
	rm -rf build

# Re-resolve constraints.txt: the newest versions within pyproject.toml's ranges, in a scratch
# environment, every extra installed (then `make test` to see that they still pass).
.PHONY: lock
lock:
	rm -rf build/lock-venv
	$(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/pip install --quiet --upgrade pip
	build/lock-venv/bin/pip install --quiet ".[test,plots,robots,bench]"
	{ sed -n '/^#/p' constraints.txt; build/lock-venv/bin/pip freeze --all --exclude robot-dynamics-codegen; } \
	    > constraints.txt.new && mv constraints.txt.new constraints.txt
	rm -rf build/lock-venv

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
	  echo "firmware-deps: installing with apt$(if $(SUDO), (through sudo, which may ask for your password)): $(FIRMWARE_PACKAGES)"; \
	  echo "firmware-deps: about 150 MB to download and 1.1 GB on disk (the toolchain 440 MB, newlib 370 MB, clang and LLVM most of the rest)"; \
	  $(SUDO) apt-get update && $(SUDO) env DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y --no-install-recommends $(FIRMWARE_PACKAGES); \
	fi

# Cross-compile the float firmware set at -O2 and -Os; print sizes and stack; check symbols,
# static data and the size targets.
firmware: $(BIN)/.installed firmware-deps
	$(BIN)/robot-codegen firmware build $(MODEL_ARGS) --out $(FIRMWARE_OUT)

# Link the firmware set and <prefix>_selftest.c into an mps2-an386 image and run it on
# qemu-system-arm with semihosting; fails unless the self-test returns 0.
firmware-test: $(BIN)/.installed-test firmware-deps
	$(BIN)/robot-codegen firmware test $(MODEL_ARGS) --opt O2 Os --out $(FIRMWARE_OUT)

# --- Benchmark (issue 6): generated C vs Pinocchio's C++ RNEA/ABA/CRBA and MuJoCo's C RK4 ---
# Not a test: prints markdown tables and writes build/bench/results.{md,json} (bench/README.md).
# By default both flag sets, -O2 and -O3 -march=native, each for the generated C and Pinocchio
# alike, in interleaved rounds; BENCH_CFLAGS="..." times that one flag set instead. It times a
# user's call (each call alone with cold caches, bench/README.md); BENCH_ARGS="--calls hot" the
# back-to-back loop (throughput-style).
# BENCH_ARGS are passed to bench/run_bench.py (e.g. "--ns 7,30 --gen-ns '' --rounds 3"; the trees
# Solo12, TALOS and the Panda with its fingers are among the default --robots, "--floating-base"
# adds Solo12 and TALOS on a free-flyer root: issue 20's targets). Its last timing step is the
# throughput table of bench-throughput (issue 19; BENCH_ARGS="--no-throughput" skips it).
# The `bench` extra brings the Eigen headers that Pinocchio's C++ API needs (cmeel-eigen).
.PHONY: bench
BENCH_CFLAGS ?=
BENCH_ARGS ?=

$(BIN)/.installed-bench: $(BIN)/.installed-test pyproject.toml
	$(PIP_EDITABLE) ".[test,bench]"
	touch $@

bench: $(BIN)/.installed-bench
	$(BIN)/robot-codegen bench --out build/bench $(if $(strip $(BENCH_CFLAGS)),--cflags="$(BENCH_CFLAGS)") $(BENCH_ARGS)

# Throughput (issue 19): states per second per core and on all cores of the batch entry points
# (scalar loop, vector shim, threads) and the RK4 rollouts against Pinocchio's abaInParallel /
# rneaInParallel and mujoco.rollout, planar7 and the Panda at both flag sets (bench/README.md),
# printed only (`make bench` puts the same rows into its report).
.PHONY: bench-throughput
THROUGHPUT_ARGS ?=
bench-throughput: $(BIN)/.installed-bench
	for model in planar7 panda; do for flags in "-O2" "-O3 -march=native"; do \
	    $(BIN)/python bench/threads_throughput.py --model $$model --flags="$$flags" $(THROUGHPUT_ARGS) || exit 1; \
	done; done

# --- Compare, reference data and the paper's figures (issue 3) ---
# `make compare LINKS=7` (or MODEL=...): the generated C against Pinocchio and MuJoCo on
# COMPARE_STATES seeded random states, and the paper case three ways; prints the table, writes
# build/<name>_compare.json, and fails when any error is over its tolerance. COMPARE_ARGS go to
# `robot-codegen compare` (e.g. "--seed 3", "--precision float", "--no-trajectory").
# `make plots LINKS=7`: the paper's Figures 2-4 as build/<name>_*.png (matplotlib, the `plots`
# extra), from build/<name>_paper_case.csv when `make run` wrote it for the same case; for a
# URDF or DH MODEL=, the joint angles, velocities and the tip's 3-D path (<name>_tip_path.png).
# `make reference-data`: rewrite tests/data from the engines (never from the generated code).
.PHONY: compare plots reference-data
COMPARE_STATES ?= 1000
COMPARE_ARGS ?=

$(BIN)/.installed-plots: $(BIN)/.installed pyproject.toml
	$(PIP_EDITABLE) ".[plots]"
	touch $@

compare: $(BIN)/.installed-test
	$(BIN)/robot-codegen compare $(MODEL_ARGS) $(CASE_ARGS) --states $(COMPARE_STATES) --build build $(COMPARE_ARGS)

plots: $(BIN)/.installed-plots
	$(BIN)/robot-codegen plots $(MODEL_ARGS) $(CASE_ARGS) --build build

reference-data: $(BIN)/.installed-test
	$(BIN)/robot-codegen reference-data --out tests/data

# --- Generated documentation (issue 17): README.md's and docs/benchmarks.md's blocks between
# GENERATED markers, rendered by generator/tools/docs_tables.py from the CLI's parser,
# docs/benchmarks.json (one bench run's tables) and docs/accuracy/*_compare.json (compare's
# output); tests/system/test_readme.py fails when a block differs from what they give.
docs: $(BIN)/.installed
	$(BIN)/python -m generator.tools.docs_tables

# After a full `make bench`: its tables become docs/benchmarks.json, then every block is rendered.
bench-docs: $(BIN)/.installed
	$(BIN)/python -m generator.tools.docs_tables --bench-results build/bench/results.json

docs-accuracy: $(BIN)/.installed-test
	$(BIN)/robot-codegen compare --links 7 --build build
	$(BIN)/robot-codegen compare --model models/panda_overlay.toml --build build
	$(BIN)/python -m generator.tools.docs_tables --compare build/planar7_compare.json build/panda_compare.json
