# Timoshenko Beam Bond Model: set-up, main job and tests.
#
#   make demo    install what is missing, build the C++ core, the YADE plugin and the LIGGGHTS
#                style, run the paper's verification cases on every engine, print a table
#   make test    the same set-up, then the C++ core tests and the pytest suite
#   make setup   only the Python side: Debian packages and the .venv with `tbbm`
#
# Debian packages come from apt-get (only those missing); YADE headers are cached under
# ~/.cache/tbbm (keyed by version); the venv sees Debian's numpy/yade (--system-site-packages).

SHELL   := /bin/bash
PY_PKGS := python3-venv python3-numpy python3-scipy python3-pandas python3-matplotlib python3-meshio python3-pytest python3-pytest-xdist python3-setuptools
VENV    := .venv
ENSURE  := yade_plugin/scripts/ensure-deps.sh
# The builds below run as many compile jobs as the machine has cores (JOBS=1 for one at a time);
# a -j given to this make is passed on instead (its job server is shared with the sub-makes).
JOBS    ?= $(shell nproc 2>/dev/null || echo 1)
SUBJOBS  = $(if $(filter -j% --jobserver%,$(MAKEFLAGS)),,-j$(JOBS))

.PHONY: setup core yade liggghts demo test test-python clean
setup: $(VENV)/bin/tbbm

$(VENV)/bin/tbbm: pyproject.toml
	@echo "== setup: Debian packages for the Python side"
	@$(ENSURE) $(PY_PKGS)
	@echo "== setup: virtual environment $(VENV) on Debian's python3, with tbbm installed editable"
	@test -x $(VENV)/bin/python || /usr/bin/python3 -m venv --system-site-packages $(VENV)
	@$(VENV)/bin/python -m pip install --quiet --no-deps --no-build-isolation --no-index -e .
	@touch $@

core:
	@echo "== core: C++ bond law (core/)"
	@$(MAKE) $(SUBJOBS) --no-print-directory -C core

yade: core
	@echo "== yade: plugin for Debian's yade (yade_plugin/; first build: five units, ~6 min of CPU, $(if $(SUBJOBS),$(JOBS) compile jobs,make's -j))"
	@$(MAKE) $(SUBJOBS) --no-print-directory -C yade_plugin

liggghts: core
	@echo "== liggghts: fix bond/timoshenko and the launcher for Debian's LIGGGHTS (liggghts_style/)"
	@$(MAKE) $(SUBJOBS) --no-print-directory -C liggghts_style

demo: setup yade liggghts
	@echo "== demo: verification cases (beam static and vibration, single bonds) on each engine"
	@$(VENV)/bin/tbbm demo --engines reference yade liggghts
	@echo "== demo: uniaxial compression of the paper-size bonded cylinder in YADE (case 48: 28,279 spheres, 115,745 bonds, the committed packing; 6-10 minutes)"
	@$(VENV)/bin/tbbm uniaxial --case 48 --size paper --engine yade --xi 0.8 --threads 2 --stop-drop 0.8 --stop-strain-factor 1.3 \
	    --packing validation/results/packing_paper.csv.gz --out out/demo-uniaxial-48-paper

test: setup yade liggghts
	@echo "== test: C++ core"
	@$(MAKE) --no-print-directory -C core test
	@echo "== test: YADE check scripts (yade_plugin/checks, 1 and 2 threads)"
	@$(MAKE) --no-print-directory -C yade_plugin check
	@echo "== test: pytest, the one-core tests on $(JOBS) workers (pytest-xdist; a test file stays on one worker)"
	@$(VENV)/bin/python -m pytest -q -n $(JOBS) --dist loadfile -m "not two_cores"
	@echo "== test: pytest, the tests that run two threads or MPI ranks, one at a time"
	@$(VENV)/bin/python -m pytest -q -m two_cores

test-python: setup
	@$(VENV)/bin/python -m pytest -q -m "not yade"

clean:
	rm -rf $(VENV) build core/build yade_plugin/build liggghts_style/build
