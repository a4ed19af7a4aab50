# aresim: make run (the reference ascent), make test, make bench
PY := .venv/bin/python
STAMP := $(shell date +%Y%m%d-%H%M%S)

.PHONY: run test bench venv clean

venv: .venv/.installed

.venv/.installed: pyproject.toml
	python3 -m venv .venv
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $@

# the node set flies the reference ascent in lockstep (bit-identical to `aresim run`), recorded to
# MCAP with a matching Rerun file, then the paper's figures are drawn from the recording
run: venv
	$(PY) -m aresim_cli launch --clock lockstep --record recordings/$(STAMP).mcap --rerun save:recordings/$(STAMP).rrd --port-base auto
	$(PY) -m aresim_cli plot recordings/$(STAMP).mcap --out recordings/$(STAMP)-figures

test: venv
	$(PY) -m pytest -q

bench: venv
	$(PY) bench/run_all.py

clean:
	rm -rf .venv build *.egg-info
