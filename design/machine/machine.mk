# Co-design of the hybrid machine (issue 22): `make design-machine` writes
# out/design_machine/<task>/ (report.md, design.json, figures, params.toml,
# scenario.toml, the gate's log) for the seven-bar and five-bar press tasks;
# `make test-design-machine-slow` runs the five-bar end to end under pytest;
# `make design-machine-doc` regenerates docs/hm_design.md and its figures from those runs.
DESIGN_MACHINE_SPECS := sevenbar fivebar

.PHONY: design-machine design-machine-doc test-design-machine-slow
design-machine: verify sim-libs
	@for t in $(DESIGN_MACHINE_SPECS); do \
	  $(PY) -m hmgen.design.machine design/specs/$${t}_press.toml --out out/design_machine/$$t || exit $$?; \
	done

test-design-machine-slow:
	$(PY) -m pytest -q -m slow tests/design/test_machine_end_to_end.py

design-machine-doc:
	$(PY) -m hmgen.design.machine.doc $(addprefix out/design_machine/,$(DESIGN_MACHINE_SPECS))
