# make -C benchmarks        : builds what it needs and runs the whole benchmark (run.sh)
# make -C benchmarks quick  : 3 s segments, 1 repetition (smoke test)
# make -C benchmarks micro  : the core's calculateForce micro benchmark (ns per call)
.PHONY: all quick micro
all:
	./run.sh
quick:
	./run.sh --quick
build/bond_micro: micro/bond_micro.cpp ../core/build/libtbbm_core.a
	@mkdir -p build
	$(CXX) -O2 -std=c++17 -I../core/include $< ../core/build/libtbbm_core.a -o $@
../core/build/libtbbm_core.a:
	$(MAKE) -C ../core
micro: build/bond_micro
	./build/bond_micro 134145 20
	./build/bond_micro 2000 1000
