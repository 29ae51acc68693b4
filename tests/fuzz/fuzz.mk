# Fuzzing and thread-safety harnesses (issue 7).  Included by the top
# Makefile, which defines PY, CC, CSTD and LIB.
#
# The harnesses compile generated/*.c themselves (not $(LIB)) so that the
# library code is instrumented by the sanitizers too.
#
#   make fuzz          >= 1e6 checked calls under ASan + UBSan, plus the
#                      pthread program under ThreadSanitizer
#   make fuzz-short    1e5 calls (what tests/test_fuzz.py runs)
#   FUZZ_SEED=n        choose the PRNG seed (default 1); runs are reproducible

FUZZ_DIR     := build/fuzz
FUZZ_BIN     := $(FUZZ_DIR)/fuzz_api
FUZZ_THREADS := $(FUZZ_DIR)/threads
FUZZ_TSAN    := $(FUZZ_DIR)/threads_tsan
FUZZ_SEED    ?= 1
FUZZ_CALLS   ?= 1000000
FUZZ_SHORT   ?= 100000
FUZZ_SAN     := -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
FUZZ_ENV     := ASAN_OPTIONS=abort_on_error=0:detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
FUZZ_GEN     := $(wildcard generated/*.c) $(wildcard generated/*.h)

.PHONY: fuzz fuzz-short fuzz-build

fuzz-build: $(FUZZ_BIN) $(FUZZ_THREADS) $(FUZZ_TSAN)

$(FUZZ_BIN): tests/fuzz/fuzz_api.c $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) $(FUZZ_SAN) -Igenerated -o $@ tests/fuzz/fuzz_api.c generated/*.c -lm

$(FUZZ_THREADS): tests/fuzz/threads.c $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) -pthread -Igenerated -o $@ tests/fuzz/threads.c generated/*.c -lm

$(FUZZ_TSAN): tests/fuzz/threads.c $(FUZZ_GEN)
	@mkdir -p $(FUZZ_DIR)
	$(CC) $(CSTD) -g -fsanitize=thread -pthread -Igenerated -o $@ tests/fuzz/threads.c generated/*.c -lm

fuzz: $(FUZZ_BIN) $(FUZZ_TSAN)
	$(FUZZ_ENV) $(FUZZ_BIN) $(FUZZ_SEED) $(FUZZ_CALLS)
	TSAN_OPTIONS=halt_on_error=1 $(FUZZ_TSAN) 4 20

fuzz-short: $(FUZZ_BIN)
	$(FUZZ_ENV) $(FUZZ_BIN) $(FUZZ_SEED) $(FUZZ_SHORT)
