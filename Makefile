# hmgen: derive -> generate C -> compile -> verify -> simulate.
#
# `make` runs the whole main job on a machine that has only python3.11, gcc
# and make; `make test` runs the test suite.  Both create .venv on first use.

PYTHON_BOOT ?= python3
VENV        := .venv
PY          := $(VENV)/bin/python
VENV_STAMP  := $(VENV)/.installed-$(shell sha1sum pyproject.toml | cut -c1-12)

CC          ?= cc
CSTD        := -std=c99 -O2 -Wall -Wextra -Werror -pedantic
LIB         := build/libfivebar.so
GEN_SOURCES := $(wildcard generated/*.c) $(wildcard generated/*.h)
STAMP       := build/verified.json

.PHONY: all derive check-generated lib verify test test-slow sim crosscheck bench fuzz clean venv

all: derive lib verify sim

venv: $(VENV_STAMP)

$(VENV_STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	@rm -f $(VENV)/.installed-*
	@touch $@

# Regenerate generated/ from the mechanism description (deterministic).
derive: $(VENV_STAMP)
	$(PY) -m codegen --out generated

# Regenerate into a temporary folder and fail on any byte of difference.
check-generated: $(VENV_STAMP)
	@tmp=$$(mktemp -d); \
	$(PY) -m codegen --out $$tmp --quiet && \
	if diff -r generated $$tmp; then echo "generated/ is current"; rm -rf $$tmp; \
	else echo "generated/ differs from a fresh derivation (see diff above)"; rm -rf $$tmp; exit 1; fi

# The library needs only generated/, a C compiler and libm.
lib: $(LIB)

$(LIB): $(GEN_SOURCES)
	@mkdir -p build
	$(CC) $(CSTD) -fPIC -shared -fvisibility=hidden -o $@ generated/*.c -lm

verify: $(LIB) $(VENV_STAMP)
	$(PY) -m tests.reference.gate --lib $(LIB) --generated generated --stamp $(STAMP)

test: $(LIB) $(VENV_STAMP)
	$(PY) -m pytest -q

test-slow: $(LIB) $(VENV_STAMP)
	$(PY) -m pytest -q -m slow

clean:
	rm -rf build out

# Each later stage owns a fragment next to its code.
-include sim/sim.mk
-include crosscheck/crosscheck.mk
-include bench/bench.mk
-include tests/tests.mk
-include tests/fuzz/fuzz.mk
