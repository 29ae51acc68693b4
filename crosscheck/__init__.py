"""Symbolic and numerical cross-check of every equation of Yu (2006).

:mod:`crosscheck.paper` transcribes the paper's equations *as printed*
(typos included); :mod:`crosscheck.compare` compares each with the derived
model of :mod:`derive`; :mod:`crosscheck.report` renders the errata report
(``docs/paper_crosscheck.json`` and ``.md``).  Run ``python -m crosscheck
--out docs``.
"""
