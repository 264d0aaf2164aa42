# The two commands of the README. Both create .venv on a fresh clone (Python 3.11+ on PATH as python3).
# make run [PORT=8000] [DATA_DIR=...]: the HTTP service on the bundled COT table and sample terrains.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.hexcot-installed

.PHONY: run test bench reproduce clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "hexcot needs Python >= 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $@

run: $(STAMP)
	$(BIN)/hexcot serve $(if $(PORT),--port $(PORT)) $(if $(DATA_DIR),--data-dir $(DATA_DIR))

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

reproduce: $(STAMP)
	$(BIN)/hexcot reproduce --out docs

clean:
	rm -rf $(VENV) build *.egg-info
