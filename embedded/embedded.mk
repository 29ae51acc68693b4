# Embedded kit (issue 11): Cortex-M4F cross build, QEMU runs, docs/embedded.md,
# and the host static library.  Included by the top Makefile, which defines
# PY, VENV_STAMP, CC and CSTD.
#
# The measured function list comes from the meta files' "functions" (one set
# per entry of their "precisions"), never from this file; the sources are
# every generated/fivebar/*.c.  The example is built once per controller precision in
# EMB_EXAMPLES (f32 when generated/fivebar/fivebar_f32.h exists).

ARM_PREFIX       ?= arm-none-eabi-
ARM_CC           := $(ARM_PREFIX)gcc
ARM_SIZE         := $(ARM_PREFIX)size
QEMU_ARM         ?= qemu-system-arm
EMB_APT_PACKAGES := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm

EMB_LIB_SOURCES  ?= $(wildcard generated/fivebar/*.c)
EMB_LIB_DEPS     := $(wildcard generated/fivebar/*.c generated/fivebar/*.h generated/fivebar/*.inc)
EMB_EXAMPLES     ?= f64 $(if $(wildcard generated/fivebar/fivebar_f32.h),f32)
EMB_METAS        ?= generated/fivebar/fivebar_meta.json
EMB_DIR          := build/embedded
EMB_DOC          ?= docs/embedded.md

# Cortex-M4 with the single-precision FPU, hard-float calling convention.
EMB_ARCH    := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
EMB_OPT     ?= -O2
EMB_CFLAGS  := $(EMB_ARCH) $(EMB_OPT) -std=c99 -Wall -Wextra -Werror -pedantic -ffunction-sections -fdata-sections
EMB_INC     := -Igenerated/fivebar -Iexamples -Iembedded -I$(EMB_DIR)
# nosys.specs: newlib with stub system calls; nothing here allocates or does
# file I/O (output goes through semihost.c).
EMB_LDFLAGS := $(EMB_ARCH) -nostartfiles --specs=nosys.specs -Wl,--gc-sections -Tembedded/m4.ld

EMB_LIB_OBJS := $(patsubst generated/fivebar/%.c,$(EMB_DIR)/lib/%.o,$(EMB_LIB_SOURCES))
EMB_SUPPORT  := $(EMB_DIR)/support/startup_m4.o $(EMB_DIR)/support/semihost.o $(EMB_DIR)/support/example_io.o
EMB_LIB_A    := $(EMB_DIR)/libfivebar_m4.a
# One measurement firmware per precision: every function in both forms does
# not fit the 1 MB part the linker script describes.
EMB_BENCHES  ?= f64 $(if $(wildcard generated/fivebar/fivebar_f32.h),f32)
EMB_ELFS     := $(EMB_EXAMPLES:%=$(EMB_DIR)/smc_1khz_%.elf) $(EMB_BENCHES:%=$(EMB_DIR)/bench_%.elf)
EMB_RUNS     := $(EMB_EXAMPLES:%=$(EMB_DIR)/smc_1khz_%.out) $(EMB_BENCHES:%=$(EMB_DIR)/bench_%.out)
EMB_PRECISION_f64 := double
EMB_PRECISION_f32 := float
# Inputs named only in pattern rules: keep them (make would delete them).
.SECONDARY: $(EMB_SUPPORT) $(EMB_BENCHES:%=$(EMB_DIR)/bench_calls_%.c)

STATIC_LIB   := build/libfivebar.a
STATIC_OBJS  := $(patsubst generated/fivebar/%.c,build/static/%.o,$(wildcard generated/fivebar/*.c))
EMB_F32_FLAG_f32 := -DEXAMPLE_CONTROLLER_F32

.PHONY: embedded embedded-build embedded-examples embedded-toolchain check-embedded lib-static embedded-ci

# Fails with the exact apt command when a tool is missing.
embedded-toolchain:
	@missing=""; \
	command -v $(ARM_CC) >/dev/null 2>&1 || missing="$$missing gcc-arm-none-eabi"; \
	if command -v $(ARM_CC) >/dev/null 2>&1 && [ ! -f "$$($(ARM_CC) $(EMB_ARCH) -print-file-name=libc.a)" ]; then \
	    missing="$$missing libnewlib-arm-none-eabi"; fi; \
	command -v $(QEMU_ARM) >/dev/null 2>&1 || missing="$$missing qemu-system-arm"; \
	if [ -n "$$missing" ]; then \
	    echo "make embedded: missing Debian packages:$$missing" >&2; \
	    echo "  install them with: apt-get install -y $(EMB_APT_PACKAGES)" >&2; \
	    exit 2; fi

embedded-build: $(EMB_ELFS)

# The example firmwares only (what tests/c/test_embedded.py runs).
embedded-examples: $(EMB_EXAMPLES:%=$(EMB_DIR)/smc_1khz_%.elf)

# Cross build, QEMU runs, and the report.  Everything in the report is
# deterministic for a given toolchain (QEMU's -icount counts instructions
# exactly), so CI can require it to be current (check-embedded).
EMB_REPORT = $(PY) embedded/report.py --build-dir $(EMB_DIR) \
    --example-out $(EMB_EXAMPLES:%=$(EMB_DIR)/smc_1khz_%.out) --bench-out $(EMB_BENCHES:%=$(EMB_DIR)/bench_%.out) \
    --lib-objs $(EMB_LIB_OBJS) --meta $(EMB_METAS) --cflags "$(EMB_CFLAGS)" \
    --arm-prefix $(ARM_PREFIX) --qemu $(QEMU_ARM)

embedded: $(EMB_RUNS) $(VENV_STAMP)
	$(EMB_REPORT) --out $(EMB_DOC) --summary $(EMB_DIR)/summary.txt
	@cat $(EMB_DIR)/summary.txt

check-embedded: $(EMB_RUNS) $(VENV_STAMP)
	@$(EMB_REPORT) --out $(EMB_DIR)/embedded.check.md
	@if diff -u $(EMB_DOC) $(EMB_DIR)/embedded.check.md; then echo "$(EMB_DOC) is current"; \
	else echo "$(EMB_DOC) differs from a fresh 'make embedded' (diff above)" >&2; exit 1; fi

$(EMB_DIR)/lib/%.o: generated/fivebar/%.c $(EMB_LIB_DEPS) | embedded-toolchain
	@mkdir -p $(@D)
	$(ARM_CC) $(EMB_CFLAGS) -fstack-usage -fcallgraph-info=su $(EMB_INC) -c $< -o $@

$(EMB_DIR)/support/%.o: embedded/%.c embedded/semihost.h examples/example_io.h | embedded-toolchain
	@mkdir -p $(@D)
	$(ARM_CC) $(EMB_CFLAGS) $(EMB_INC) -c $< -o $@

$(EMB_DIR)/support/example_io.o: examples/example_io.c examples/example_io.h | embedded-toolchain
	@mkdir -p $(@D)
	$(ARM_CC) $(EMB_CFLAGS) $(EMB_INC) -c $< -o $@

$(EMB_LIB_A): $(EMB_LIB_OBJS)
	@rm -f $@
	$(ARM_PREFIX)ar rcs $@ $^

$(EMB_DIR)/smc_1khz_%.elf: examples/smc_1khz.c examples/controller_real.h $(EMB_SUPPORT) $(EMB_LIB_A)
	$(ARM_CC) $(EMB_CFLAGS) $(EMB_F32_FLAG_$*) $(EMB_INC) -fstack-usage -c examples/smc_1khz.c -o $(EMB_DIR)/smc_1khz_$*.o
	$(ARM_CC) $(EMB_LDFLAGS) -Wl,-Map=$(EMB_DIR)/smc_1khz_$*.map -o $@ $(EMB_DIR)/smc_1khz_$*.o $(EMB_SUPPORT) $(EMB_LIB_A) -lm

# gen_calls.py, qemu.py and report.py use only the standard library; the venv
# is order-only so a pyproject change does not rebuild the firmware.
$(EMB_DIR)/bench_calls_%.c: $(EMB_METAS) embedded/gen_calls.py params/table1.toml | $(VENV_STAMP)
	@mkdir -p $(@D)
	$(PY) embedded/gen_calls.py --precision $(EMB_PRECISION_$*) --out $@ $(EMB_METAS)

$(EMB_DIR)/bench_%.elf: $(EMB_DIR)/bench_calls_%.c embedded/bench_main.c embedded/bench.h $(EMB_SUPPORT) $(EMB_LIB_A)
	$(ARM_CC) $(EMB_CFLAGS) $(EMB_INC) -fstack-usage -c $(EMB_DIR)/bench_calls_$*.c -o $(EMB_DIR)/bench_calls_$*.o
	$(ARM_CC) $(EMB_CFLAGS) $(EMB_INC) -c embedded/bench_main.c -o $(EMB_DIR)/bench_main_$*.o
	$(ARM_CC) $(EMB_LDFLAGS) -Wl,-Map=$(EMB_DIR)/bench_$*.map -o $@ $(EMB_DIR)/bench_main_$*.o $(EMB_DIR)/bench_calls_$*.o \
	    $(EMB_SUPPORT) $(EMB_LIB_A) -lm

$(EMB_DIR)/smc_1khz_%.out: $(EMB_DIR)/smc_1khz_%.elf embedded/qemu.py | $(VENV_STAMP)
	$(PY) embedded/qemu.py --out $@ $<

$(EMB_DIR)/bench_%.out: $(EMB_DIR)/bench_%.elf embedded/qemu.py | $(VENV_STAMP)
	$(PY) embedded/qemu.py --icount --out $@ $<

# Host static library next to the shared one: position-independent, so it can
# go into a user's shared object, and hidden visibility, so only the
# FIVEBAR_API functions are exported from there.
lib-static: $(STATIC_LIB)

$(STATIC_LIB): $(STATIC_OBJS)
	@rm -f $@
	ar rcs $@ $^

build/static/%.o: generated/fivebar/%.c $(EMB_LIB_DEPS)
	@mkdir -p $(@D)
	$(CC) $(CSTD) -fPIC -fvisibility=hidden -c $< -o $@

# Consumer builds (static library, pkg-config, CMake both ways, C++).
embedded-ci:
	embedded/ci.sh
