# The verification gate, one rule per registered mechanism (included by the
# top Makefile, which defines PY and VENV_STAMP).  `make verify` gates every
# mechanism; `make verify-<name>` one.  Each writes the stamp at
# codegen.cbuild.paths(<name>).stamp only if every check passes.

VERIFY_MECHANISMS := $(shell python3 -m codegen.cbuild mechanisms)

.PHONY: verify $(addprefix verify-,$(VERIFY_MECHANISMS))

# lib first: it compiles every library on every core, then each gate runs.
verify: lib $(addprefix verify-,$(VERIFY_MECHANISMS))

define VERIFY_RULE
# The library path comes from codegen/cbuild.py, made relative to match the
# top Makefile's build/lib<name>.so rules.
verify-$(1): $$(patsubst $$(CURDIR)/%,%,$$(shell python3 -m codegen.cbuild path lib --mechanism $(1))) $$(VENV_STAMP)
	$$(PY) -m hmgen.verify --mechanism $(1)
endef

$(foreach m,$(VERIFY_MECHANISMS),$(eval $(call VERIFY_RULE,$(m))))
