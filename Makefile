# Two entry points (README): `make run` and `make test`. Both set everything up first.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)
SOURCES := $(shell find spacerobot fmus -type f \( -name '*.py' -o -name '*.toml' \) -not -path '*__pycache__*') build_fmus.py

.PHONY: setup build run test toolchain kernel test-win64 bench validate campaign browser clean native native-win64 c-host mutation interop

setup: $(STAMP)

$(STAMP): pyproject.toml setup.py cosim/_kernel.c
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	rm -f $(VENV)/.installed-*
	touch $@

build: build/SpaceRobot.ssp

build/SpaceRobot.ssp: $(STAMP) $(SOURCES)
	$(PY) build_fmus.py

# NATIVE=1: the same study on the native FMUs (built first; needs a C++ compiler)
run: build kernel
ifdef NATIVE
	@$(MAKE) --no-print-directory native
	$(PY) -m study --ssp build/native/SpaceRobot.ssp --out results
else
	$(PY) -m study --ssp build/SpaceRobot.ssp --out results
endif

# The tools first: as root with apt-get (CI) the C host's build installs the C compiler, which the
# set-up then finds for the master's compiled loop (cosim/_kernel.c) and `make native` for the
# native FMUs, and `make browser` Chromium for the viewer's browser test.
# A tool that is absent lets the tests that need it skip (with the reason); a build that fails
# where its tool is present fails make test (a broken native build must not pass as skips).
HAVE_CXX = command -v $${CXX:-c++} >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1
test: toolchain build kernel
	@if $(HAVE_CXX); then $(MAKE) --no-print-directory native; \
	 else echo "make test: no C++ compiler: the native tests will skip"; fi
	$(PY) -m pytest

toolchain:
	@$(MAKE) --no-print-directory browser || echo "make test: no chromium (see above); the browser test will skip"
	@tests/hosts/build.sh || { status=$$?; [ $$status = 3 ] || exit $$status; \
	  echo "make test: no C host (see above); tests/test_c_host.py will skip"; }

# The master's compiled loop, cosim/_kernel.c (docs/master.md): pip builds it with the package if a
# C compiler is there; this builds it if one was installed after the environment was made.
kernel: $(STAMP)
	@$(PY) -c "import cosim.kernel as k; raise SystemExit(not k.AVAILABLE)" 2>/dev/null \
		|| if command -v $${CC:-cc} >/dev/null 2>&1; then \
		  $(PY) -m pip install --quiet --no-deps -e . && \
		  $(PY) -c "import cosim.kernel as k; raise SystemExit(0 if k.AVAILABLE else 'make kernel: the compiled loop was built but does not load')"; \
		else echo "make: no C compiler: the master runs its Python loop (cosim/kernel.py)"; fi

# The C FMI host of tests/test_c_host.py (tests/hosts/fmi2host.c -> build/hosts/fmi2host). As root
# with apt-get (CI) it installs its build dependencies itself; otherwise it names what is missing.
c-host:
	tests/hosts/build.sh

bench: build kernel
	@$(MAKE) --no-print-directory native || echo "make bench: no native build (see above); no native rows"
	$(PY) -m verification.bench --ssp build/SpaceRobot.ssp --native build/native --out results/bench.json

# Native (C++) twins of the four FMUs and their SSP, in build/native/ (native/README.md)
NATIVE_SOURCES := $(shell find native -type f -not -path '*__pycache__*')

native: build/native/SpaceRobot.ssp

build/native/SpaceRobot.ssp: build/SpaceRobot.ssp $(NATIVE_SOURCES)
	@command -v $${CXX:-c++} >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || \
		{ echo "make native: no C++ compiler found (install g++, or set CXX)" >&2; exit 1; }
	$(PY) -m native.build --jobs 2

# The same native FMUs with a win64 DLL besides the linux64 .so (opt-in, not in `make test`):
# cross-compiled with PyPI's zig (pip install -e '.[cross]'), into build/native-win64/
native-win64: build/native-win64/SpaceRobot.ssp

build/native-win64/SpaceRobot.ssp: build/native/SpaceRobot.ssp $(NATIVE_SOURCES)
	@$(PY) -c 'import ziglang' 2>/dev/null || $(PY) -m pip install --quiet -e '.[cross]'
	$(PY) -m native.cross --jobs 1

# The win64 tier (on demand, not in `make test`/CI: a cold zig build takes ~10 min on 2 cores):
# the cross build, wine (Debian's wine64, installed as root), tests/test_native_win64.py
test-win64: native-win64
	@command -v wine >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
		--no-install-recommends wine64 >/dev/null; } || echo "wine missing: the wine tests will skip"
	$(PY) -m pytest --win64 tests/test_native_win64.py

campaign: build
	$(PY) -m campaigns run campaigns/examples/fsmc-vs-smc.toml --out results/campaign --if-changed restart

validate: build
	$(PY) -m verification.validate --out results/validation

# Headless Chromium for the viewer's browser test (Debian package; tests/test_viewer.py skips
# without it). Installs only as root and only when missing, so it is safe to repeat.
browser:
	@if command -v chromium >/dev/null 2>&1; then echo "chromium: $$(command -v chromium)"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
			--no-install-recommends chromium >/dev/null && echo "chromium installed"; \
	else echo "chromium missing and not root: the browser test will skip"; fi
# Mutation testing, on demand and on a schedule (docs/testing.md), never in `make test` or CI:
# mutmut 3 over SCOPE (core: spacerobot/, plumbing: fmus/common/, master: cosim/; default all
# three, one after the other), each scope with its fast kill set from pyproject.toml
# [tool.mutation.<scope>], run by verification/mutation.py in build/mutation/<scope>/.
# MUTANTS='fmus.common.slave*' (with one SCOPE) limits the run; MUTATION_JOBS the children.
SCOPE ?= core plumbing master
MUTANTS ?=
MUTATION_JOBS ?= 2
mutation: $(STAMP)
	$(PY) -m verification.mutation --install
	@for scope in $(SCOPE); do \
	  $(PY) -m verification.mutation $$scope --jobs $(MUTATION_JOBS) $(MUTANTS) || exit 1; done

# Interop matrix (docs/interop.md): the SSP in every engine we can reach, 20 s at 1 ms each.
# CoFmuPy gets its own venv (build/venv-cofmupy, from PyPI: it pins old fmpy/pythonfmu).
# The c-host row needs the C host and the native FMUs: built here as `make test` does (or said why not).
interop: build
	$(PY) -m verification.interop setup-cofmupy build/venv-cofmupy || true
	@tests/hosts/build.sh || echo "make interop: no C host (see above); the c-host row says so"
	@$(MAKE) --no-print-directory native || echo "make interop: no native build (see above); the c-host row says so"
	$(PY) -m verification.interop --ssp build/SpaceRobot.ssp --native-ssp build/native/SpaceRobot.ssp \
		--out docs/interop.md

clean:
	rm -rf build results mutants
