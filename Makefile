# Two entry points for a fresh machine: `make demo` and `make test`.
# Both create .venv/ on first use and are quick once it is installed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NP     ?= 2

.PHONY: demo test lint format test-long test-paraview docs install liggghts paraview bench bench-speed bench-commits bench-time-to-result bench-scaling bench-calibration bench-fracture clean-runs

install: liggghts $(STAMP)

# LIGGGHTS 3.8.0 from Debian (packing stage, packing.engine = "liggghts"); no recommends, which would
# pull in paraview. Quick when present; without root or apt it says how to get it and goes on.
LIGGGHTS_LIB := $(firstword $(wildcard /usr/lib/*-linux-gnu/libliggghts.so.3 /usr/lib/libliggghts.so.3))
liggghts:
ifeq ($(LIGGGHTS_LIB),)
	@if command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  apt-get install -y --no-install-recommends liggghts >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq --no-install-recommends liggghts; } || \
	  echo "LIGGGHTS could not be installed from Debian; everything but packing.engine = \"liggghts\" works without it"; \
	elif command -v apt-get >/dev/null 2>&1 && command -v sudo >/dev/null 2>&1; then \
	  sudo apt-get install -y --no-install-recommends liggghts || \
	  { sudo apt-get update -qq && sudo apt-get install -y -qq --no-install-recommends liggghts; } || \
	  echo "LIGGGHTS could not be installed from Debian; everything but packing.engine = \"liggghts\" works without it"; \
	else \
	  echo "LIGGGHTS not installed (needs the Debian package liggghts: apt-get install -y --no-install-recommends liggghts);"; \
	  echo "everything but packing.engine = \"liggghts\" works without it"; \
	fi
endif

# ParaView 5.11 from Debian with Xvfb, for the tests that load `cdem vtk`'s state script in it (about 210 MB,
# 3 min on first install, which the 20-minute budget of `make test` has no room for): `make test-paraview`
# installs it and runs those tests; `make test` runs them wherever ParaView is installed, else skips them
# with the install command.
paraview:
	@if command -v pvpython >/dev/null 2>&1 && command -v xvfb-run >/dev/null 2>&1; then :; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  apt-get install -y -qq --no-install-recommends paraview python3-paraview xvfb xauth >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq --no-install-recommends paraview python3-paraview xvfb xauth >/dev/null; } || \
	  echo "ParaView could not be installed from Debian; its test is skipped"; \
	else \
	  echo "ParaView not installed (apt-get install paraview python3-paraview xvfb xauth): its test is skipped"; \
	fi

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	@# setuptools' note on editable installs is no failure: silenced, so that make does not look failed
	PYTHONWARNINGS='ignore:Editable installation' $(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/cdem doctor
	touch $(STAMP)

demo: install
	$(BIN)/cdem run cases/ucs_small_calibrated.toml --out runs/ucs_small_calibrated --ranks $(NP)
	$(BIN)/cdem report runs/ucs_small_calibrated

# the suite in two passes: the tests of one rank on NP workers at once (pytest-xdist, each file on one
# worker), then those that use both cores themselves (marker two_ranks) one at a time
test: install lint
	$(BIN)/python -m pytest -q -n $(NP) --dist loadfile -m 'not long and not two_ranks' --durations=15
	$(BIN)/python -m pytest -q -m 'two_ranks and not long' --durations=15

# ruff's lint and format check and mypy over the typed core (pyproject.toml: [tool.ruff], [tool.mypy])
lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

format: install
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

test-paraview: install paraview
	$(BIN)/python -m pytest -q tests/test_paraview_state.py

# the documentation site: its generated pages (case keys, lab tests' keys, commands), then the build into
# build/site/ with warnings as errors (`.venv/bin/mkdocs serve` shows it while editing)
docs: install
	$(BIN)/python -c "from cdem.reference import write_references; write_references('docs')"
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

test-long: install
	$(BIN)/python -m pytest -q -m long

bench: $(STAMP)
	$(BIN)/python bench/bench_overhead.py

# before / after of the speed levers on the calibration cylinder, 3pb_small and 4pb_rc_small (2 ranks,
# about an hour on 2 cores); writes bench/results/speed.md
bench-speed: $(STAMP)
	$(BIN)/python bench/bench_speed.py --ranks $(NP)

# the speed-up of the current code over an older commit, run back to back on the same specimens (ucs_tiny and
# beam_tiny_rc_cdem, 2 rounds, NP ranks; e.g. `make bench-commits REV=610fc77`); writes bench/results/commits.md
bench-commits: $(STAMP)
	@test -n "$(REV)" || { echo "give the older commit: make bench-commits REV=<commit>"; exit 2; }
	$(BIN)/python bench/bench_commits.py --against $(REV) --ranks $(NP)

# time to result (packing, loading, report) of the calibration cylinder from an empty folder, an older commit
# against the current code, 2 rounds, NP ranks; e.g. `make bench-time-to-result REV=b39a713`
bench-time-to-result: $(STAMP)
	@test -n "$(REV)" || { echo "give the older commit: make bench-time-to-result REV=<commit>"; exit 2; }
	$(BIN)/python bench/bench_time_to_result.py --against $(REV) --ranks $(NP)

# strong scaling of the loading stage: one packed specimen on 1 and NP ranks; writes bench/results/scaling.md
bench-scaling: $(STAMP)
	$(BIN)/python bench/bench_scaling.py cases/ucs_small_calibrated.toml --ranks 1,$(NP)

# rerun the final compression test of every committed calibration record (fc, E and the specimen against
# the record; exit 1 when one moved by more than 2 %)
bench-calibration: $(STAMP)
	$(BIN)/cdem recheck cases/calibration/*.calibration.json --out runs/recheck

# the fracture bands of the calibrated concrete from the committed results under validation/; writes
# bench/results/fracture.md
bench-fracture: $(STAMP)
	$(BIN)/python bench/bench_fracture.py

clean-runs:
	rm -rf runs/
