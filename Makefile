# Two entry points (README): `make run` and `make test`. Both set everything up first.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
SOURCES := $(shell find spacerobot fmus -type f \( -name '*.py' -o -name '*.toml' \) -not -path '*__pycache__*') build_fmus.py

.PHONY: setup build run test bench validate campaign interop clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	rm -f $(VENV)/.installed-*
	touch $@

build: build/SpaceRobot.ssp

build/SpaceRobot.ssp: $(STAMP) $(SOURCES)
	$(PY) build_fmus.py

run: build
	$(PY) -m study --ssp build/SpaceRobot.ssp --out results

test: build
	$(PY) -m pytest

bench: build
	$(PY) -m verification.bench --ssp build/SpaceRobot.ssp --out results/bench.json

campaign: build
	$(PY) -m campaigns run campaigns/examples/fsmc-vs-smc.toml --out results/campaign --if-changed restart

validate: build
	$(PY) -m verification.validate --out results/validation

# Interop matrix (docs/interop.md): the SSP in every engine we can reach, 20 s at 1 ms each.
# CoFmuPy gets its own venv (build/venv-cofmupy, from PyPI: it pins old fmpy/pythonfmu).
interop: build
	$(PY) -m verification.interop setup-cofmupy build/venv-cofmupy || true
	$(PY) -m verification.interop --ssp build/SpaceRobot.ssp --out docs/interop.md

clean:
	rm -rf build results
