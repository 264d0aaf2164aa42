# The two commands of the README. Both create .venv on a fresh clone (Python 3.11+ on PATH as python3).
# make run [PORT=8000] [DATA_DIR=...]: the HTTP service on the bundled COT table and sample terrains.
# make test: the whole suite (make fuzz: the long property tests). make lint: ruff (lint + format check) and mypy. make wheel-smoke: the built wheel
# in a fresh venv, run from outside the checkout (.ci/smoke-wheel).
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.hexcot-installed

.PHONY: run test fuzz lint complexity format wheel-smoke bench reproduce clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "hexcot needs Python >= 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,lint]'
	@touch $@

run: $(STAMP)
	$(BIN)/hexcot serve $(if $(PORT),--port $(PORT)) $(if $(DATA_DIR),--data-dir $(DATA_DIR))

# The suite runs on $(TEST_WORKERS) pytest-xdist workers; tests that time a live service share one worker (their
# xdist_group, tests/conftest.py). PYTHONHASHSEED fixes set orders inside Hypothesis strategies (tests/fuzzing.py:
# the suite's examples are the same every run). The slowest 20 tests and the wall time are printed at the end.
TEST_WORKERS ?= 2
test: $(STAMP)
	@start=$$(date +%s); PYTHONHASHSEED=0 $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup \
		--durations=20 --durations-min=1; status=$$?; \
		echo "make test: wall time $$(( $$(date +%s) - start )) s (pytest-xdist, $(TEST_WORKERS) workers)"; exit $$status

# Open-ended property testing (not part of `make test`): a new seed each run, FUZZ_SCALE times the suite's
# examples, and failing examples saved to tests/hypothesis-examples, which the suite replays once committed.
fuzz: $(STAMP)
	HEXCOT_FUZZ=1 $(BIN)/python -m pytest -q -o addopts=-ra -p no:cacheprovider -n $(TEST_WORKERS) \
		-m hypothesis

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	MYPY=$(BIN)/mypy .ci/typecheck

# Cyclomatic complexity (ruff's C901, mccabe): every function over 10, most complex first. Reported, never failing;
# `make lint` fails only past the ceiling in pyproject.toml ([tool.ruff.lint.mccabe]).
complexity: $(STAMP)
	@$(BIN)/ruff check --select C901 --config 'lint.mccabe.max-complexity = 10' --config 'lint.per-file-ignores = {}' \
		--output-format concise --exit-zero . | grep C901 | sort -t'(' -k2 -n -r; \
		echo "make complexity: functions over 10 listed above (make lint's ceiling: pyproject.toml)"

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

wheel-smoke: $(STAMP)
	PYTHON=$(BIN)/python .ci/smoke-wheel

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

reproduce: $(STAMP)
	$(BIN)/hexcot reproduce --out docs

clean:
	rm -rf $(VENV) build dist *.egg-info
