# Closed-loop simulation (issue 4).  Included by the top Makefile, which
# defines PY, CC, CSTD, LIB, STAMP, GEN_SOURCES and the targets verify / lib.
#
# build/libhmsim.so is the C simulation loop (sim/csrc/hmsim.c) compiled with
# the same generated sources as $(LIB), so one ctypes call runs a whole case.

HMSIM     := build/libhmsim.so
HMSIM_SRC := sim/csrc/hmsim.c sim/csrc/hmsim.h

$(HMSIM): $(HMSIM_SRC) $(GEN_SOURCES)
	@mkdir -p build
	$(CC) $(CSTD) -fPIC -shared -o $@ sim/csrc/hmsim.c generated/*.c -Igenerated -Isim/csrc -lm

sim: verify $(HMSIM)
	$(PY) -m sim run sim/scenarios/paper.toml --out out/paper
