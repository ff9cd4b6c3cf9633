# TBBM plugin for Debian's yade (yade-double 2023.02a), built out of tree.
#
#   make -C yade_plugin            deps (apt-get, only if missing), YADE 2025.2.0 headers (cached),
#                                  the core (make -C ../core), libtbbm_yade.so, symbol guard,
#                                  install into the prefix folder build/prefix
#   make -C yade_plugin check      run the check scripts in checks/ through ./tbbm-yade
#   make -C yade_plugin clean      remove build/ (not the header cache)
#
# Run scripts with the wrapper:  yade_plugin/tbbm-yade script.py [args]
# Layout-relevant flags reproduce Debian's yade-double build (see README.md); do not change them.

SHELL := /bin/sh
# Command-line variables of this make must not reach the core's make (it has its own BUILD, SRCS...).

MAKEOVERRIDES =
HERE := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))

YADE_SRC_VERSION ?= 2025.2.0
TBBM_CACHE       ?= $(HOME)/.cache/tbbm
YADE_SRC         := $(TBBM_CACHE)/yade-src-$(YADE_SRC_VERSION)
YADE_STAMP       := $(YADE_SRC)/.complete
YADE_LIBDIR      ?= /usr/lib/x86_64-linux-gnu/yade-double
YADE_MULTIARCH   ?= x86_64-linux-gnu
DEPS_PKGS        ?= libboost-all-dev libeigen3-dev python3-dev libopenmpi-dev yade bzip2

CORE_DIR   ?= $(abspath $(HERE)/../core)
CORE_LIB   := $(CORE_DIR)/build/libtbbm_core.a
CORE_INC   := $(CORE_DIR)/include

BUILD      := $(HERE)/build
OBJDIR     := $(BUILD)/obj
PREFIX     ?= $(BUILD)/prefix
PLUGIN_DIR := $(PREFIX)/lib/$(YADE_MULTIARCH)/yade-double
LIB        := $(BUILD)/libtbbm_yade.so
INSTALLED  := $(PLUGIN_DIR)/libtbbm_yade.so
SYMSTAMP   := $(BUILD)/symbols.ok
# Written by `tbbm-yade --selfcheck` when the layout probe (a separate yade process) passed.
LAYOUT_OK  := $(PLUGIN_DIR)/.tbbm-selfcheck.ok

# Few translation units: each one with YADE headers takes ~75 s.
SRCS ?= TbbmSelfCheck.cpp TimoshenkoBond.cpp TbbmBondEngine.cpp TbbmPlaneEngine.cpp TbbmStructuralLoad.cpp
OBJS := $(addprefix $(OBJDIR)/,$(SRCS:.cpp=.o))

PY_INC ?= $(shell /usr/bin/python3 -c 'import sysconfig; print(sysconfig.get_paths()["include"])' 2>/dev/null || echo /usr/include/python3.11)
MPI_INC ?= /usr/lib/$(YADE_MULTIARCH)/openmpi/include

CXX ?= g++
OPT ?= -O2
# Defines of Debian's yade-double build: a missing one compiles and loads, then reads garbage.
YADE_DEFS := -DYADE_BOOST_LOG -DBOOST_LOG_DYN_LINK -DMAX_LOG_LEVEL=5 -DYADE_COMPLEX_MP \
  -DYADE_REAL_BIT=64 -DYADE_REAL_DEC=15 -DEIGEN_DONT_VECTORIZE -DEIGEN_DONT_ALIGN \
  -DEIGEN_DISABLE_UNALIGNED_ARRAY_ASSERT -DYADE_ODEINT -DYADE_VTK -DYADE_OPENMP -DYADE_GTS \
  -DYADE_OPENGL -DYADE_QT5 -DQT_NO_KEYWORDS -DFLOW_ENGINE -DLINSOLV -DYADE_MPI -DTWOPHASEFLOW \
  -DYADE_LS_DEM -DYADE_FEM -DYADE_GL2PS -DLBM_ENGINE -DTHERMAL -DPARTIALSAT -DYADE_POTENTIAL_PARTICLES
# Silence two Boost deprecation notes (no effect on code or layout).
QUIET_DEFS := -DBOOST_BIND_GLOBAL_PLACEHOLDERS -DBOOST_ALLOW_DEPRECATED_HEADERS
CXXFLAGS_ALL := -std=c++17 -fPIC -fopenmp $(OPT) $(YADE_DEFS) $(QUIET_DEFS) -I$(HERE)/src -I$(CORE_INC) \
  -I$(YADE_SRC) -I/usr/include/eigen3 -I$(PY_INC) -I$(MPI_INC) -MMD -MP $(EXTRA_CXXFLAGS)
LDFLAGS_ALL := -shared -fopenmp $(EXTRA_LDFLAGS)

.PHONY: all deps headers core install check selfcheck clean FORCE
all: install

deps:
	@$(HERE)/scripts/ensure-deps.sh $(DEPS_PKGS)

headers: $(YADE_STAMP)
$(YADE_STAMP): | deps
	@$(HERE)/scripts/fetch-yade-headers.sh $(YADE_SRC_VERSION) $(TBBM_CACHE)

# The core has its own Makefile; it decides whether anything is out of date.
# (Development only: TBBM_NO_CORE=1 SRCS=TbbmSelfCheck.cpp builds the self-check alone.)
ifeq ($(TBBM_NO_CORE),1)
CORE_LIB :=
core: ;
else
core: | deps
	@test -f $(CORE_DIR)/Makefile || { echo "ERROR: $(CORE_DIR)/Makefile not found (the TBBM core is needed)" >&2; exit 1; }
	$(MAKE) -C $(CORE_DIR)

$(CORE_LIB): core ;
endif

# Under make -j the units compile side by side: every message is one line naming its unit, and the
# compiler's own output is held back and printed in one piece when its unit is done.
$(OBJDIR)/%.o: $(HERE)/src/%.cpp | $(YADE_STAMP) core
	@mkdir -p $(OBJDIR)
	@echo "CXX $(notdir $<): started (~75 s per unit on an idle core)"
	@t0=$$(date +%s); log=$@.log; \
	if $(CXX) $(CXXFLAGS_ALL) -c $< -o $@ >$$log 2>&1; then \
	  echo "CXX $(notdir $<): compiled in $$(( $$(date +%s) - t0 )) s"; cat $$log >&2; rm -f $$log; \
	else cat $$log >&2; rm -f $$log; echo "CXX $(notdir $<): FAILED (compiler output above)" >&2; exit 1; fi

$(LIB): $(OBJS) $(CORE_LIB)
	$(CXX) $(LDFLAGS_ALL) -o $@ $(OBJS) $(CORE_LIB)

$(SYMSTAMP): $(LIB) $(HERE)/scripts/check-symbols.sh
	@$(HERE)/scripts/check-symbols.sh $(LIB) $(YADE_LIBDIR)
	@touch $@

$(INSTALLED): $(LIB) $(SYMSTAMP)
	@mkdir -p $(PLUGIN_DIR)
	cp -f $(LIB) $@.tmp && mv -f $@.tmp $@

$(PLUGIN_DIR)/py:
	@mkdir -p $(PLUGIN_DIR)
	ln -sfn $(YADE_LIBDIR)/py $@

# The layout self-check of the installed plugin, in a separate yade process: a build whose class
# layouts do not match Debian's yade (e.g. a define of YADE_DEFS missing) fails here, with the
# mismatching values or, if the probe crashed, the signal, instead of at the first script.
$(LAYOUT_OK): $(INSTALLED) $(PLUGIN_DIR)/py $(HERE)/tbbm-yade $(HERE)/py/tbbm_run.py $(HERE)/py/tbbm_yade.py
	@echo "layout self-check of $(INSTALLED) (a separate yade process, ~2 s)"
	@rm -f $@; TBBM_YADE_PREFIX=$(PREFIX) $(HERE)/tbbm-yade --selfcheck || { \
	  echo "ERROR: the plugin in $(PREFIX) does not match this yade (see above); the build failed" >&2; exit 1; }

install: $(INSTALLED) $(PLUGIN_DIR)/py $(LAYOUT_OK)
	@echo "installed: $(INSTALLED)"
	@echo "run:       $(HERE)/tbbm-yade script.py [args]"

selfcheck: install
	TBBM_YADE_PREFIX=$(PREFIX) $(HERE)/tbbm-yade --selfcheck

# Each check script (raises on failure) with 1 and 2 OpenMP threads.
CHECK_THREADS ?= 1 2
check: install
	@set -e; for s in $(HERE)/checks/check*.py; do for j in $(CHECK_THREADS); do \
	  echo "=== $$(basename $$s) -j$$j"; out=$$(mktemp); \
	  if $(HERE)/tbbm-yade -j$$j $$s >$$out 2>&1; then \
	    grep -v '^Welcome to Yade\|^Using python\|^TCP python\|^XMLRPC\|^Running script' $$out || true; rm -f $$out; \
	  else cat $$out; rm -f $$out; echo "FAILED: $$(basename $$s) -j$$j"; exit 1; fi; \
	done; done; echo "all checks passed"

clean:
	rm -rf $(BUILD)

-include $(OBJS:.o=.d)
