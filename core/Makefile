# TBBM core: static library (position independent, for shared host plugins), driver, tests.
# Out-of-source: everything goes to build/. Nothing is downloaded.

CXX      ?= g++
CXXFLAGS ?= -O3
# AVX2 where the processor has it (the batch kernel steps four bonds in one register), as one fixed
# instruction set with generic tuning (x86-64-v3: Haswell, Zen and later), not -march=native. No fused
# multiply-add contraction (-ffp-contract=off): every operation is a rounded IEEE add, multiply, divide
# or square root, so a bond's bits are those of the same bond stepped alone, of a vector lane or the
# scalar path, on any x86-64 processor and with or without AVX2 (GCC's contraction and per-processor
# tuning had moved the rounding: the tiny compression scene stopped at step 70500 built native on one
# server, 74875 on another). Without AVX2: baseline x86-64, the same bits. `make CORE_ARCH=` too.
CORE_ARCH ?= $(shell grep -qw avx2 /proc/cpuinfo && grep -qw fma /proc/cpuinfo && echo -march=x86-64-v3)
CXXFLAGS += -std=c++17 -fPIC -Wall -Wextra -Wpedantic -ffp-contract=off $(CORE_ARCH)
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

$(BUILD)/obj/%.o: src/%.cpp $(HDRS) Makefile
	@mkdir -p $(dir $@)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) -c $< -o $@


$(LIB): $(OBJS)
	@mkdir -p $(dir $@)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/bond_driver: tools/bond_driver.cpp $(LIB) $(HDRS)
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $< $(LIB) -o $@

$(BUILD)/test_core: tests/test_core.cpp $(LIB) $(HDRS) Makefile
	$(CXX) $(CPPFLAGS) $(CXXFLAGS) $< $(LIB) -o $@

test: $(BUILD)/test_core
	./$(BUILD)/test_core

clean:
	rm -rf $(BUILD)
