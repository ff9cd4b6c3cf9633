# TBBM core: static library (position independent, for shared host plugins), driver, tests.
# Out-of-source: everything goes to build/. Nothing is downloaded.

CXX      ?= g++
CXXFLAGS ?= -O3
# FMA and AVX2 where the processor has them (~15 % on the bond kernel), as one fixed instruction set
# with generic tuning (x86-64-v3: Haswell, Zen and later), not -march=native: GCC's per-processor
# tuning moves the rounding of the bond law, which the non-viscous damping amplifies after the first
# failures (the tiny compression scene stopped at step 70500 built native on one server, 74875 on
# another; x86-64-v3 gives 74875 on both). Without AVX2 or FMA: baseline x86-64. `make CORE_ARCH=` too.
CORE_ARCH ?= $(shell grep -qw avx2 /proc/cpuinfo && grep -qw fma /proc/cpuinfo && echo -march=x86-64-v3)
CXXFLAGS += -std=c++17 -fPIC -Wall -Wextra -Wpedantic $(CORE_ARCH)
CPPFLAGS += -Iinclude
AR       ?= ar

BUILD := build
LIB   := $(BUILD)/libtbbm_core.a
SRCS  := src/common.cpp src/strengths.cpp src/timoshenko_bond.cpp src/hertz_mindlin.cpp src/plane_contact.cpp src/time_step.cpp src/structural_loads.cpp \
         src/harness.cpp
OBJS  := $(SRCS:src/%.cpp=$(BUILD)/obj/%.o)
HDRS  := $(wildcard include/tbbm/*.hpp) src/vec3.hpp

.PHONY: all test clean

all: $(LIB) $(BUILD)/bond_driver $(BUILD)/test_core

$(BUILD)/obj/%.o: src/%.cpp $(HDRS)
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@

# The harness (leap-frog step, energies) and the structural loads without fused multiply-add: its results are those of the
# same expressions in NumPy and in the hosts' own code, whatever processor built the library.
$(BUILD)/obj/harness.o: CXXFLAGS += -ffp-contract=off
$(BUILD)/obj/structural_loads.o: CXXFLAGS += -ffp-contract=off

$(LIB): $(OBJS)
	@mkdir -p $(dir $@)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/bond_driver: tools/bond_driver.cpp $(LIB) $(HDRS)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $< $(LIB) -o $@

$(BUILD)/test_core: tests/test_core.cpp $(LIB) $(HDRS)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $< $(LIB) -o $@

test: $(BUILD)/test_core
	./$(BUILD)/test_core

clean:
	rm -rf $(BUILD)
