# hmgen: derive -> generate C -> compile -> verify -> simulate.
#
# `make` runs the whole main job on a machine that has only python3.11, gcc
# and make; `make test` runs the test suite.  Both create .venv on first use.

PYTHON_BOOT ?= python3
VENV        := .venv
PY          := $(VENV)/bin/python
VENV_STAMP  := $(VENV)/.installed-$(shell sha1sum pyproject.toml | cut -c1-12)

CC          ?= cc
# Flags and names come from codegen/cbuild.py, the one place that owns them.
CBUILD      := $(PYTHON_BOOT) -m codegen.cbuild
CSTD        := $(shell $(CBUILD) flags strict)
CSHARED     := $(shell $(CBUILD) flags shared)
# Added for the batch unit <p>_batch.c only (vectorised state loops).
CBATCH      := $(shell $(CBUILD) flags batch)
MECHANISMS  := $(shell $(CBUILD) mechanisms)
# The default mechanism (the registry's first) is the one at generated/.
LIB         := build/lib$(firstword $(MECHANISMS)).so
STAMP       := build/$(firstword $(MECHANISMS)).verified.json
# Every mechanism, the default included, has its folder generated/<name>/.
gendir       = generated/$(1)
LIBS        := $(foreach m,$(MECHANISMS),build/lib$(m).so)

.PHONY: all derive check-generated lib test test-slow sim crosscheck bench fuzz clean venv robustness design identified-control bench-batch check-package

all: derive lib verify sim

venv: $(VENV_STAMP)

$(VENV_STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	@echo "installing the pinned dependencies into $(VENV) (about a minute on a fresh machine)..."
	@$(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip
	@$(PY) -m pip install --quiet --disable-pip-version-check -e ".[test]"
	@echo "installed."
	@rm -f $(VENV)/.installed-*
	@touch $@

# Regenerate generated/ from every registered description (deterministic;
# files whose bytes do not change are not touched).
derive: $(VENV_STAMP)
	@set -e; for m in $(MECHANISMS); do \
	  $(PY) -m hmgen.codegen --mechanism $$m --out $$($(CBUILD) path generated --mechanism $$m); done

# Regenerate into a temporary folder and fail on any byte of difference.
check-generated: $(VENV_STAMP)
	@set -e; tmp=$$(mktemp -d); status=0; \
	for m in $(MECHANISMS); do \
	  g=$$($(CBUILD) path generated --mechanism $$m); \
	  $(PY) -m hmgen.codegen --mechanism $$m --out $$tmp/$$m --quiet; \
	  for f in $$(cd $$tmp/$$m && find . -type f); do cmp -s $$tmp/$$m/$$f $$g/$$f || { diff -u $$g/$$f $$tmp/$$m/$$f | head -40; status=1; }; done; \
	  for f in $$g/*.c $$g/*.h $$g/*.json $$g/casadi/*; do [ -e $$tmp/$$m/$$(realpath --relative-to=$$g $$f) ] || { echo "stale: $$f"; status=1; }; done; \
	done; rm -rf $$tmp; \
	if [ $$status = 0 ]; then echo "generated/ is current for: $(MECHANISMS)"; \
	else echo "generated/ differs from a fresh derivation (see above)"; exit 1; fi

# Each library needs only its generated folder, a C compiler and libm.  Its
# translation units (flat and model forms, bounded-stack forms, each in both
# precisions, and the batch unit) compile to objects of their own, so
# `make lib` compiles them on every core; the C loop links the flat unit's
# object instead of compiling it again.
NPROC := $(shell nproc 2>/dev/null || echo 2)
lib:
	@$(MAKE) --no-print-directory -j$(NPROC) $(LIBS)

# The batch unit is compiled on its own, with CBATCH; as plain C99 (the
# embedder's "cc *.c -lm") it also works, one state at a time.
define LIB_RULE
GEN_DEPS_$(1) := $(wildcard $(call gendir,$(1))/*.h $(call gendir,$(1))/*.inc)
LIB_OBJS_$(1) := $(patsubst $(call gendir,$(1))/%.c,build/obj/$(1)/%.o,$(filter-out %_batch.c,$(wildcard $(call gendir,$(1))/*.c)))

build/obj/$(1)/%.o: $(call gendir,$(1))/%.c $$(GEN_DEPS_$(1))
	@mkdir -p build/obj/$(1)
	$$(CC) $$(CSTD) $$(CSHARED) -c -o $$@ $$<

build/$(1)_batch.o: $(call gendir,$(1))/$(1)_batch.c $$(GEN_DEPS_$(1))
	@mkdir -p build
	$$(CC) $$(CSTD) $$(CSHARED) $$(CBATCH) -c -o $$@ $(call gendir,$(1))/$(1)_batch.c

build/lib$(1).so: build/$(1)_batch.o $$(LIB_OBJS_$(1))
	@mkdir -p build
	$$(CC) $$(CSTD) $$(CSHARED) -o $$@ $$(LIB_OBJS_$(1)) build/$(1)_batch.o -lm
endef
$(foreach m,$(MECHANISMS),$(eval $(call LIB_RULE,$(m))))


# -n auto: one pytest worker per core (pytest-xdist), whole files per worker
# so that a module's fixtures are built once.
test: $(LIB) $(VENV_STAMP)
	$(PY) -m pytest -q -n auto --dist loadfile

test-slow: $(LIB) $(VENV_STAMP)
	$(PY) -m pytest -q -m slow -n auto --dist loadfile

clean:
	rm -rf build out

# The installed package (issue 17): wheel -> fresh venv outside the checkout
# -> `hmgen sim run paper` and the API from a script (tests/installed/).
check-package: $(VENV_STAMP)
	tests/installed/check.sh $(PY)

# Each later stage owns a fragment next to its code; a missing one is an error
# (include, not -include), so no target disappears silently.
include verify/verify.mk
include sim/sim.mk
include crosscheck/crosscheck.mk
include bench/bench.mk
include tests/tests.mk
include tests/fuzz/fuzz.mk
include mutation/mutate.mk
include embedded/embedded.mk
include design/machine/machine.mk

# The robustness study of issue 16 (studies/sweeps/robustness.toml): ~2400 runs.
robustness: sim
	$(PY) -m hmgen sweep studies/sweeps/robustness.toml --out out/robustness

# Issue 14, item 4: identify the five-bar from a simulated experiment, then
# run the paper's controllers with the result (docs/identified_control.md).
identified-control: sim
	$(PY) -m hmgen identified-control --out out/identified_control
	cp out/identified_control/report.md docs/identified_control.md

# The batch API's time per state from 1 to 1e6 states (issue 16).
bench-batch: lib $(VENV_STAMP)
	$(PY) -m hmgen.bench.batch_scaling --out out/bench

# Motion design (issue 15): hybrid machine vs direct drive, and an optimal servo motion.
design: verify
	$(PY) -m hmgen hybrid-vs-direct --out docs
	$(PY) -m hmgen design design/specs/fivebar_dwell.toml --out out/design
	$(PY) -m hmgen design design/specs/sevenbar_dwell.toml --out out/design_sevenbar
	$(PY) -m hmgen cv-fluctuation sim/scenarios/cv_motor.toml --out out/cv_fluctuation
