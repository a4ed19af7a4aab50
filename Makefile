# aresim: make run (the reference ascent), make test, make bench; make lock refreshes requirements.lock
PY := .venv/bin/python
STAMP := $(shell date +%Y%m%d-%H%M%S)
RECORDINGS ?= recordings
RUN_ARGS ?=

.PHONY: run test test-latest bench venv lock proto clean fsw-c

venv: .venv/.installed

# Every package, transitive and build-time ones included, comes from the hashed lock; the project itself
# is installed without dependency resolution, then the numba cache is filled so that no later command
# pays for compilation.
.venv/.installed: pyproject.toml requirements.lock
	python3 -m venv .venv
	$(PY) -m pip install -q --require-hashes --no-deps -r requirements.lock
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	$(PY) -m aresim.cli compile
	touch $@

# the node set flies the reference ascent in lockstep (bit-identical to `aresim run --wind design`)
# in the paper's design wind (its Figs. 12-19 are flown in it), recorded to MCAP with a matching
# Rerun file, then the paper's figures are drawn from the recording (RECORDINGS and RUN_ARGS let the
# test suite fly the same command briefly into a scratch folder)
run: venv
	$(PY) -m aresim.cli launch --clock lockstep --wind design --record $(RECORDINGS)/$(STAMP).mcap \
	  --rerun save:$(RECORDINGS)/$(STAMP).rrd --port-base auto $(RUN_ARGS)
	$(PY) -m aresim.cli plot $(RECORDINGS)/$(STAMP).mcap --out $(RECORDINGS)/$(STAMP)-figures

test: venv
	$(PY) -m pytest -q

# the suite against the newest releases that pyproject.toml allows, in a separate environment: run it
# before refreshing the lock, and whenever a dependency has a new release
test-latest:
	rm -rf .venv-latest
	python3 -m venv .venv-latest
	.venv-latest/bin/python -m pip install -q --upgrade pip
	.venv-latest/bin/python -m pip install -q --upgrade -e '.[test]'
	.venv-latest/bin/python -m aresim.cli compile
	.venv-latest/bin/python -m pytest -q

# regenerates requirements.lock (newest releases within pyproject.toml's ranges, with hashes) using uv;
# --upgrade because uv otherwise keeps the versions already pinned in the output file
lock:
	python3 -m venv .venv-tools
	.venv-tools/bin/python -m pip install -q 'uv>=0.9,<1'
	printf 'setuptools>=77\n' | .venv-tools/bin/uv pip compile pyproject.toml - --extra test \
	  --generate-hashes --universal --python-version 3.11 --no-header --upgrade -o requirements.lock

# regenerates messages/aresim_pb2.py (grpcio-tools' protoc) and messages/c/aresim_msgs.h from the
# contract messages/aresim.proto; the tests fail while a committed file differs from what this writes
proto: venv
	$(PY) -m aresim.messages.generate
	$(PY) -m aresim.messages.generate_c

# the C flight computer (fsw_c/) with cc: C99, no floating-point contraction, warnings as errors
# (aresim/build_c.py holds the flags); the parameter block it loads: aresim export-fsw
fsw-c: venv
	$(PY) -m aresim.build_c --out build/fsw/aresim_fc
	$(PY) -m aresim.cli export-fsw --out build/fsw/ares_i.fswp

bench: venv
	$(PY) bench/run_all.py

clean:
	rm -rf .venv .venv-latest .venv-tools build *.egg-info
