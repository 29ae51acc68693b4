# Cross-check of every equation of Yu (2006) against the derived model.
# Included by the top Makefile (which defines PY and VENV_STAMP).

CROSSCHECK_OUT := docs/paper_crosscheck.json docs/paper_crosscheck.md

.PHONY: crosscheck check-crosscheck

# Regenerate the errata report (deterministic: seeded, no timestamps).
crosscheck: $(VENV_STAMP)
	$(PY) -m hmgen.crosscheck --out docs

# Regenerate into a temporary folder and fail on any byte of difference.
check-crosscheck: $(VENV_STAMP)
	@tmp=$$(mktemp -d); \
	$(PY) -m hmgen.crosscheck --out $$tmp --quiet && \
	if diff $$tmp/paper_crosscheck.json docs/paper_crosscheck.json && \
	   diff $$tmp/paper_crosscheck.md docs/paper_crosscheck.md; then \
	  echo "docs/paper_crosscheck.* are current"; rm -rf $$tmp; \
	else echo "docs/paper_crosscheck.* differ from a fresh cross-check (see diff above; run make crosscheck)"; \
	  rm -rf $$tmp; exit 1; fi
