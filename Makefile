# Two entry points (README): `make run` and `make test`. Both set everything up first.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
SOURCES := $(shell find spacerobot fmus -type f \( -name '*.py' -o -name '*.toml' \) -not -path '*__pycache__*') build_fmus.py

.PHONY: setup build run test bench validate campaign mutation clean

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

# Mutation testing, on demand (not in `make test` or CI): mutmut 3 over the core with the fast
# kill set of pyproject.toml [tool.mutmut]; survivors and score in docs/testing.md.
# MUTANTS='spacerobot.fuzzy*' limits the run; MUTATION_JOBS sets the parallel children.
MUTANTS ?=
MUTATION_JOBS ?= 2
mutation: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,mutation]'
	$(VENV)/bin/mutmut run --max-children $(MUTATION_JOBS) $(MUTANTS)
	$(VENV)/bin/mutmut results > mutants/survivors.txt; \
	  echo "survivors: $$(grep -c ': survived' mutants/survivors.txt || true)" \
	       "(list: mutants/survivors.txt, \`$(VENV)/bin/mutmut show NAME\` for the diff)"

clean:
	rm -rf build results mutants
