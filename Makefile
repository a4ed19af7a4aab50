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

run: venv
	RERUN_ANALYTICS=false $(PY) -m aresim_cli run --out recordings/$(STAMP).mcap --plots recordings/$(STAMP)-figures

test: venv
	$(PY) -m pytest -q

bench: venv
	$(PY) bench/run_all.py

clean:
	rm -rf .venv build *.egg-info
