# Closed-loop simulation, for every registered mechanism.  Included by the
# top Makefile, which defines PY, CC, CSTD, CSHARED (flags from
# codegen/cbuild.py), MECHANISMS, gendir and the targets verify and
# build/lib<p>.so for each mechanism.
#
# Per mechanism <p> (names: python3 -m codegen.cbuild mechanisms; paths and
# flags: codegen/cbuild.py):
#   build/libhmsim_<p>.so   the C loop (sim/csrc/hmsim.c) compiled against
#                           <p>_plant.h with the generated double-precision
#                           unit <p>.c (the stamp covers it), so one ctypes
#                           call runs a whole case;
#   build/libhmbatch_<p>.so the batch API (runtime/csrc/batch.c), linked against
#                           build/lib<p>.so with an $ORIGIN rpath.

SIM_MECHANISMS := $(MECHANISMS)
SIM_CFLAGS     := $(CSTD) $(CSHARED)
SIM_LIBS       := $(shell $(CBUILD) flags libs)
SIM_LOOP       := $(shell $(CBUILD) flags loop)
SIM_DEFAULT    := $(firstword $(SIM_MECHANISMS))
sim_gen         = $(call gendir,$(1))

define SIM_MECHANISM_RULES
build/libhmsim_$(1).so: sim/csrc/hmsim.c sim/csrc/hmsim.h build/obj/$(1)/$(1).o
	@mkdir -p build
	$$(CC) $$(SIM_CFLAGS) $$(SIM_LOOP) -DHM_PLANT_HEADER='"$(1)_plant.h"' -I$(call sim_gen,$(1)) -Isim/csrc -o $$@ \
	    sim/csrc/hmsim.c build/obj/$(1)/$(1).o $$(SIM_LIBS)

build/libhmbatch_$(1).so: runtime/csrc/batch.c build/lib$(1).so $$(wildcard $(call sim_gen,$(1))/*.h)
	@mkdir -p build
	$$(CC) $$(SIM_CFLAGS) -DHM_PLANT_HEADER='"$(1)_plant.h"' -DHM_BATCH_HEADER='"$(1)_batch.h"' -I$(call sim_gen,$(1)) -o $$@ runtime/csrc/batch.c \
	    -Lbuild -l$(1) -Wl,-rpath,'$$$$ORIGIN' $$(SIM_LIBS)
endef
$(foreach m,$(SIM_MECHANISMS),$(eval $(call SIM_MECHANISM_RULES,$(m))))

HMSIM        := build/libhmsim_$(SIM_DEFAULT).so
HMSIM_LIBS   := $(foreach m,$(SIM_MECHANISMS),build/libhmsim_$(m).so)
HMBATCH_LIBS := $(foreach m,$(SIM_MECHANISMS),build/libhmbatch_$(m).so)

.PHONY: sim-libs
sim-libs:
	@$(MAKE) --no-print-directory -j$(NPROC) $(HMSIM_LIBS) $(HMBATCH_LIBS)

# The batch libraries are built here so that runtime.batch works right after
# `make` (runtime.batch also builds a missing one on first use).
sim: verify sim-libs
	$(PY) -m hmgen.sim run sim/scenarios/paper.toml --out out/paper
	$(PY) -m hmgen.sim run sim/scenarios/slidercrank.toml --out out/slidercrank
	$(PY) -m hmgen.sim run sim/scenarios/fourbar.toml --out out/fourbar
	$(PY) -m hmgen.sim run sim/scenarios/sevenbar.toml --out out/sevenbar
