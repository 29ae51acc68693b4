# Test-stage targets (included by the top Makefile, which defines PY, CC,
# CSTD, CBUILD, MECHANISMS, gendir and VENV_STAMP).
#
# The C harnesses (tests/csrc, tests/fuzz) are written against a function
# table that tests/drivertable.py writes from each library's meta.json into
# build/drivers/<m>_drivertable.h, so they build for any mechanism.

CASAN       := $(shell $(CBUILD) flags asan)
DRV_DIR     := build/drivers
PARAM_FILES := $(wildcard params/*.toml)
# MECH=name limits verify-asan to one mechanism (default: every registered one).
ASAN_MECHS  := $(or $(MECH),$(MECHANISMS))

.PHONY: verify-asan verify-c-hygiene verify-gate-fails

# The table header and the ASan driver of mechanism $(1).
define DRV_RULE
$(DRV_DIR)/$(1)_drivertable.h: tests/drivertable.py $(call gendir,$(1))/$(1)_meta.json $(PARAM_FILES)
	$(PYTHON_BOOT) -m tests.drivertable $(call gendir,$(1))/$(1)_meta.json $$@ --params $(PARAM_FILES)

build/asan_driver_$(1): tests/csrc/asan_driver.c $(DRV_DIR)/$(1)_drivertable.h $(wildcard $(call gendir,$(1))/*.c $(call gendir,$(1))/*.h)
	$$(CC) $$(CSTD) $$(CASAN) -I$(call gendir,$(1)) -I$(DRV_DIR) -DDRV_TABLE_HEADER='"$(1)_drivertable.h"' \
	    tests/csrc/asan_driver.c $(call gendir,$(1))/*.c -lm -o $$@
endef
$(foreach m,$(MECHANISMS),$(eval $(call DRV_RULE,$(m))))

# Every exported function at a sweep of states of every parameter set, both
# modes, and the error paths, under ASan + UBSan, for each mechanism.
verify-asan: $(foreach m,$(ASAN_MECHS),build/asan_driver_$(m))
	@set -e; for m in $(ASAN_MECHS); do ./build/asan_driver_$$m; done

# Strict build, no-allocation and sanitizer checks as pytest tests.
verify-c-hygiene: $(VENV_STAMP)
	$(PY) -m pytest -q tests/c/test_c_hygiene.py tests/c/test_every_description_under_asan.py

# Mutants of generated/ (in a temp dir) must be rejected by the gate.
verify-gate-fails: $(VENV_STAMP)
	$(PY) -m pytest -q tests/gate/test_gate_rejects_broken_library.py

# The suite uses the gated libraries and the C loops in build/ when they are
# current (tests/conftest.py), instead of compiling its own copies.
test test-slow: $(LIBS) $(HMSIM_LIBS)
