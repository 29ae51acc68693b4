"""Base parameters and friction of a mechanism from measured angles and torques.

The pipeline, one module per step:

- :mod:`.data`: read and check the CSV (``t,<q_ind...>,<tau...>``);
- :mod:`.filtering`: zero-phase low-pass, differentiation, decimation;
- :mod:`.estimate`: stacked regressor with friction columns, weighted
  least squares, rank and standard errors;
- :mod:`.realise`: one physical parameter set reproducing theta-hat;
- :mod:`.experiment`: simulated measurements (tests, demonstrations);
- :mod:`.outputs`: identified.json, identified.toml, figures, report.md.

``python -m hmgen.ident.identify`` (:mod:`ident.identify`) runs it end to end.
"""
