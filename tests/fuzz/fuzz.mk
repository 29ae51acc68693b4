# Fuzzing and thread-safety harnesses (issue 7).  Included by the top
# Makefile after tests/tests.mk, whose DRV_RULE writes the function table
# build/drivers/<m>_drivertable.h from the mechanism's meta.json.
#
# The harnesses compile the generated sources themselves (not the shared
# library) so that the library code is instrumented by the sanitizers too.
#
#   make fuzz          >= 1e6 checked calls under ASan + UBSan, plus the
#                      pthread program under ThreadSanitizer
#   make fuzz-short    1e5 calls (what tests/c/test_fuzz.py runs)
#   MECH=name          fuzz that mechanism (default: the registry's first)
#   FUZZ_SEED=n        choose the PRNG seed (default 1); runs are reproducible

MECH         ?= $(firstword $(MECHANISMS))
FUZZ_DIR     := build/fuzz
FUZZ_BIN     := $(FUZZ_DIR)/fuzz_api_$(MECH)
FUZZ_THREADS := $(FUZZ_DIR)/threads_$(MECH)
FUZZ_TSAN    := $(FUZZ_DIR)/threads_tsan_$(MECH)
FUZZ_SEED    ?= 1
FUZZ_CALLS   ?= 1000000
FUZZ_SHORT   ?= 100000
FUZZ_ENV     := ASAN_OPTIONS=abort_on_error=0:detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
FUZZ_GDIR    := $(call gendir,$(MECH))
FUZZ_GEN     := $(wildcard $(FUZZ_GDIR)/*.c) $(wildcard $(FUZZ_GDIR)/*.h)
FUZZ_TABLE   := $(DRV_DIR)/$(MECH)_drivertable.h
FUZZ_INC     := -I$(FUZZ_GDIR) -I$(DRV_DIR) -DDRV_TABLE_HEADER='"$(MECH)_drivertable.h"'
CTSAN        := $(shell $(CBUILD) flags tsan)

.PHONY: fuzz fuzz-short fuzz-build

fuzz-build: $(FUZZ_BIN) $(FUZZ_THREADS) $(FUZZ_TSAN)

$(FUZZ_BIN): tests/fuzz/fuzz_api.c $(FUZZ_TABLE) $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) $(CASAN) $(FUZZ_INC) -o $@ tests/fuzz/fuzz_api.c $(FUZZ_GDIR)/*.c -lm

$(FUZZ_THREADS): tests/fuzz/threads.c $(FUZZ_TABLE) $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) -pthread $(FUZZ_INC) -o $@ tests/fuzz/threads.c $(FUZZ_GDIR)/*.c -lm

$(FUZZ_TSAN): tests/fuzz/threads.c $(FUZZ_TABLE) $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) $(CTSAN) $(FUZZ_INC) -o $@ tests/fuzz/threads.c $(FUZZ_GDIR)/*.c -lm

fuzz: $(FUZZ_BIN) $(FUZZ_TSAN)
	$(FUZZ_ENV) $(FUZZ_BIN) $(FUZZ_SEED) $(FUZZ_CALLS)
	TSAN_OPTIONS=halt_on_error=1 $(FUZZ_TSAN) 4 20

fuzz-short: $(FUZZ_BIN)
	$(FUZZ_ENV) $(FUZZ_BIN) $(FUZZ_SEED) $(FUZZ_SHORT)
