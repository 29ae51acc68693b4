# Benchmarks (issue 6).  Included by the top Makefile, which defines PY, CC,
# CSTD, CSHARED, CBUILD, LIB, GEN_SOURCES and VENV_STAMP; sim/sim.mk
# (included before this file) defines HMSIM.
#
# build/bench_c        C timing harness linked against $(LIB).
# build/bench_c_raw    the same harness with the checking layer compiled in,
#                      so it can call the internal CasADi body and time the
#                      input checks.
# Both read the model calls and sizes from the plant header of the default
# mechanism (BENCH_MECH); the batch library is sim/sim.mk's.

BENCH_MECH  := $(firstword $(MECHANISMS))
BENCH_GDIR  := $(call gendir,$(BENCH_MECH))
BENCH_C     := build/bench_c
BENCH_RAW   := build/bench_c_raw
BENCH_SRC   := bench/csrc/bench_c.c
BENCH_PLANT := -I$(BENCH_GDIR) -DHM_PLANT_HEADER='"$(BENCH_MECH)_plant.h"'
HMBATCH     := build/libhmbatch_$(BENCH_MECH).so

$(BENCH_C): $(BENCH_SRC) $(LIB)
	@mkdir -p build
	$(CC) $(CSTD) $(BENCH_PLANT) -o $@ $(BENCH_SRC) -Lbuild -l$(BENCH_MECH) -Wl,-rpath,'$$ORIGIN' -lm

$(BENCH_RAW): $(BENCH_SRC) $(GEN_SOURCES)
	@mkdir -p build
	$(CC) $(CSTD) $(BENCH_PLANT) -DBENCH_RAW_SOURCE='"$(BENCH_MECH).c"' \
	    -DBENCH_RAW_BODY=$(BENCH_MECH)_cg_inverse_dynamics -o $@ $(BENCH_SRC) -lm

# The peers are optional extras ([bench]: MuJoCo; [pinocchio]: the pin wheel
# and Eigen's headers for the C++ harness): whatever does not install, the
# benchmark runs without its rows and says why in the report.  bench.extras
# installs only the missing pins, never an editable copy of the project (the
# venv may be shared).  The MuJoCo and Pinocchio harnesses are compiled by
# python -m hmgen.bench against the installed wheels (build/bench_mujoco_<version>,
# build/bench_pinocchio_<version>; the latter takes minutes, once).
bench: $(VENV_STAMP) $(LIB) $(HMSIM) $(HMBATCH) $(BENCH_C) $(BENCH_RAW)
	$(PY) -m hmgen.bench.extras bench pinocchio || echo "bench: installing an extra failed; its rows will be skipped"
	$(PY) -m hmgen.bench --out out/bench
	cp out/bench/report.md BENCHMARKS.md
