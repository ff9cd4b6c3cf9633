# TBBM for Debian's LIGGGHTS 3.8: fix styles bond/timoshenko, tbbm/leapfrog, tbbm/contacts,
# tbbm/plane and tbbm/load, the launcher
# build/liggghts-tbbm and the LD_PRELOAD library build/libtbbm_liggghts_preload.so.
# `make` installs missing Debian packages (only if missing, says what it does), builds the core
# (../core) and then everything here into build/. Incremental.

DEB_PACKAGES := liggghts libliggghts-dev openmpi-bin libopenmpi-dev
CORE     := ../core
CORE_LIB := $(CORE)/build/libtbbm_core.a
BUILD    := build

CXX      := mpicxx
CXXFLAGS ?= -O2
# No fused multiply-add in the fixes' own energy and force sums either (the core builds its harness,
# the leap-frog step and energies, so): a CXXFLAGS with -march=... does not change their bits.
CXXFLAGS += -std=c++17 -fPIC -Wall -Wextra -Wno-unused-parameter -ffp-contract=off
CPPFLAGS += -DOMPI_SKIP_MPICXX -DMPICH_SKIP_MPICXX -I. -I/usr/include/liggghts -I$(CORE)/include

STYLE_SRCS := fix_bond_timoshenko.cpp fix_tbbm_leapfrog.cpp fix_tbbm_contacts.cpp fix_tbbm_plane.cpp fix_tbbm_load.cpp \
              tbbm_register.cpp
STYLE_OBJS := $(STYLE_SRCS:%.cpp=$(BUILD)/obj/%.o)
HDRS       := $(wildcard *.h) $(wildcard $(CORE)/include/tbbm/*.hpp)

.PHONY: all deps core clean test

all: deps core $(BUILD)/liggghts-tbbm $(BUILD)/libtbbm_liggghts_preload.so

deps:
	@../yade_plugin/scripts/ensure-deps.sh $(DEB_PACKAGES)

core:
	$(MAKE) -C $(CORE)

$(CORE_LIB): core

# the objects include Debian's LIGGGHTS headers: under make -j they must wait for `deps`
$(BUILD)/obj/%.o: %.cpp $(HDRS) | deps
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

$(BUILD)/obj/liggghts_tbbm.o: liggghts_tbbm.cpp $(HDRS) | deps
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

# the core library holds the laws and the harness (harness.o: tbbm::leapfrogSphere, the energies)
# -rdynamic: the executable exports its LAMMPS::create so libliggghts' PLT call binds to it
$(BUILD)/liggghts-tbbm: $(BUILD)/obj/liggghts_tbbm.o $(STYLE_OBJS) $(CORE_LIB)
	$(CXX) -rdynamic $^ -o $@ -lliggghts -ldl

$(BUILD)/libtbbm_liggghts_preload.so: $(STYLE_OBJS) $(CORE_LIB)
	$(CXX) -shared $^ -o $@ -lliggghts -ldl

test: all
	cd .. && /usr/bin/python3 -m pytest tests/test_liggghts_engine.py -q

clean:
	rm -rf $(BUILD)
