# Two commands on a fresh machine: `make demo` and `make test`. Each creates .venv on first use.
# torch is installed first, pinned, so that nothing later pulls a different (CUDA) build.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
TORCH := torch==2.13.0
# Extras installed into .venv; CI adds ray (`make test EXTRAS=rl,test,ray`) so that the RLlib test runs.
EXTRAS ?= rl,test

.PHONY: demo test bench clean clean-cache

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet $(TORCH)
	$(PY) -m pip install --quiet -e ".[$(EXTRAS)]"
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/drlplan demo --out out/demo

test: $(STAMP)
	$(PY) -m pytest -q

DATA ?= ../shared/data

bench: $(STAMP)
	$(VENV)/bin/drlplan bench geometry --out benchmarks/results
	$(VENV)/bin/drlplan bench maps --data $(DATA) --out benchmarks/results
	$(VENV)/bin/drlplan bench planners --suite pocket --out benchmarks/results
	$(VENV)/bin/drlplan bench planners --suite pythonrobotics --out benchmarks/results
	$(VENV)/bin/drlplan bench planners --suite tpcap --data $(DATA) --out benchmarks/results
	$(VENV)/bin/drlplan bench planners --suite nav2 --data $(DATA) --out benchmarks/results --repeats 1 --no-ompl
	$(VENV)/bin/drlplan bench sim --out benchmarks/results
	$(VENV)/bin/drlplan bench route --out benchmarks/results
	$(PY) benchmarks/readme_tables.py

clean: clean-cache
	rm -rf $(VENV) out .pytest_cache

# numba's on-disk cache is checked against each function's own file only: after editing a compiled helper,
# the cached kernels of other modules that inlined it keep the old code until this runs.
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
