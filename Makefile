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
	$(BIN)/pip install --quiet -e ".[test]"
	touch $@

# Generate the C for the model, build the harness and run the paper's case.
run: $(BIN)/.installed
	$(BIN)/planar-codegen simulate $(MODEL_ARGS) --out generated_c --build build

generate: $(BIN)/.installed
	$(BIN)/planar-codegen generate $(MODEL_ARGS) --out generated_c

test: $(BIN)/.installed-test
	$(BIN)/python -m pytest -q

clean:
	rm -rf build
