# Two entry points for a fresh machine: `make demo` and `make test`.
# Both create .venv/ on first use and are quick once it is installed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NP     ?= 2

.PHONY: demo test test-long install bench clean-runs

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/cdem doctor
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/mpiexec -n $(NP) $(BIN)/cdem run cases/ucs_small.toml --out runs/ucs_small
	$(BIN)/cdem report runs/ucs_small

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-long: $(STAMP)
	$(BIN)/python -m pytest -q -m long

bench: $(STAMP)
	$(BIN)/python bench/bench_overhead.py

clean-runs:
	rm -rf runs/
