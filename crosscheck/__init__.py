"""Symbolic and numerical cross-check of every equation of Yu (2006).

:mod:`crosscheck.paper` transcribes the paper's equations *as printed*
(typos included).  :mod:`crosscheck.core` holds what every check is made of
(state, compared part, check base class, registry, formatting) and
:mod:`crosscheck.verdict` the pure functions that decide "agrees" or
"disagrees".  The checks live by paper section in
:mod:`crosscheck.kinematics` (Sec. 2.2), :mod:`crosscheck.dynamics`
(Sec. 2.1, 2.3.1), :mod:`crosscheck.properties` (Sec. 2.3.2, Appendix) and
:mod:`crosscheck.control` (Sec. 3).  :mod:`crosscheck.context` builds the
derived model once per run; :mod:`crosscheck.compare` runs the checks;
:mod:`crosscheck.report` renders ``docs/paper_crosscheck.json`` and ``.md``.
Parameter names and order come from ``generated/fivebar/fivebar_meta.json``
(:mod:`crosscheck.meta`), Tables 1 and 2 from ``params/``
(:mod:`crosscheck.tables`).  Run ``python -m hmgen.crosscheck --out docs``.
"""
