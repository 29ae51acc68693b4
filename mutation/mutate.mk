# Mutation testing (included by the top Makefile, which defines PY, LIB and VENV_STAMP).
#
#   make mutate                               every module of mutation/modules.toml
#   make mutate MODULE=sim/metrics.py         one module
#   make mutate MODULE=sim/report.py MUTATE_ARGS='--tests "tests/sim/test_report.py -k ratio"'
#
# Report: out/mutation/report.md (and results.json).  Exit 1 if a module breaks
# its policy (zero survivors, or no more than mutation/baseline.json).

MODULE      ?=
MUTATE_ARGS ?=

.PHONY: mutate mutate-baseline

mutate: $(LIB) $(VENV_STAMP)
	$(PY) mutation/run.py $(if $(MODULE),--module $(MODULE)) $(MUTATE_ARGS)

# Re-measure the baseline of the 'baseline'-policy modules (commit mutation/baseline.json when it falls).
mutate-baseline: $(LIB) $(VENV_STAMP)
	$(PY) mutation/run.py --update-baseline $(if $(MODULE),--module $(MODULE)) $(MUTATE_ARGS)
