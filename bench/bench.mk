# Benchmarks (issue 6).  Included by the top Makefile, which defines PY, CC,
# CSTD, LIB, GEN_SOURCES and VENV_STAMP; sim/sim.mk (included before this
# file) defines HMSIM.
#
# build/libhmbatch.so  the Python-facing batch API (sim/batch.py), linked
#                      against $(LIB) with an $ORIGIN rpath.
# build/bench_c        C timing harness linked against $(LIB).
# build/bench_c_raw    the same harness compiled with the generated sources
#                      (no -fvisibility=hidden) so it can call the internal
#                      CasADi body and time the input checks.

HMBATCH   := build/libhmbatch.so
BENCH_C   := build/bench_c
BENCH_RAW := build/bench_c_raw
BENCH_SRC := bench/csrc/bench_c.c

$(HMBATCH): sim/csrc/batch.c $(LIB)
	@mkdir -p build
	$(CC) $(CSTD) -fPIC -shared -fvisibility=hidden -Igenerated -o $@ sim/csrc/batch.c \
	    -Lbuild -lfivebar -Wl,-rpath,'$$ORIGIN' -lm

$(BENCH_C): $(BENCH_SRC) $(LIB)
	@mkdir -p build
	$(CC) $(CSTD) -Igenerated -o $@ $(BENCH_SRC) -Lbuild -lfivebar -Wl,-rpath,'$$ORIGIN' -lm

$(BENCH_RAW): $(BENCH_SRC) $(GEN_SOURCES)
	@mkdir -p build
	$(CC) $(CSTD) -DBENCH_RAW -Igenerated -o $@ $(BENCH_SRC) generated/*.c -lm

# The MuJoCo extra is optional: if it does not install, the benchmark runs
# without the MuJoCo rows and says why in the report.
bench: $(VENV_STAMP) $(LIB) $(HMSIM) $(HMBATCH) $(BENCH_C) $(BENCH_RAW)
	$(PY) -m pip install --quiet -e ".[bench]" || echo "bench: installing the [bench] extra failed; MuJoCo rows will be skipped"
	$(PY) -m bench --out out/bench
