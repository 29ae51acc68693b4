# Test-stage targets (included by the top Makefile, which defines PY, CC, CSTD, LIB, STAMP).

ASAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1
ASAN_DRIVER := build/asan_driver

.PHONY: verify-asan verify-c-hygiene verify-gate-fails

# Every exported function at 576 Table 1 states and the error paths, under ASan + UBSan.
verify-asan: $(ASAN_DRIVER)
	./$(ASAN_DRIVER)

$(ASAN_DRIVER): tests/csrc/asan_driver.c $(GEN_SOURCES)
	@mkdir -p build
	$(CC) $(CSTD) $(ASAN_FLAGS) -Igenerated tests/csrc/asan_driver.c generated/*.c -lm -o $@

# Strict build, no-allocation and sanitizer checks as pytest tests.
verify-c-hygiene: $(VENV_STAMP)
	$(PY) -m pytest -q tests/test_c_hygiene.py

# Mutants of generated/ (in a temp dir) must be rejected by the gate.
verify-gate-fails: $(VENV_STAMP)
	$(PY) -m pytest -q tests/test_gate_rejects_broken_library.py
