# fcomp: two commands do all the set-up on a fresh machine (see README.md).
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: test test-fast reproduce bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV) || python3 -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test,bench]'
	$(BIN)/python -m fcomp.sim.warm
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

reproduce: $(STAMP)
	$(BIN)/fcomp sweep configs/table2.toml --out results --check-conditioning
	$(BIN)/fcomp sweep configs/table3.toml --out results --check-conditioning
	$(BIN)/fcomp report results
	for f in 6 7 8 9; do $(BIN)/fcomp plot configs/fig$$f.toml --out results/fig$$f.png; done

bench: $(STAMP)
	$(BIN)/python bench/sweep_speed.py
	$(BIN)/python bench/sweep_scaling.py
	$(BIN)/python bench/sweep_scaling.py --backend dask
	$(BIN)/python bench/run.py
	$(BIN)/python bench/cli_startup.py
	$(BIN)/python bench/sweep_backend.py

clean:
	rm -rf $(VENV) build *.egg-info
