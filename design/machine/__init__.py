"""Co-design of a hybrid machine: linkage, counterweights, flywheel and servo motion together.

``hmgen design-machine SPEC --out DIR`` (or :func:`design_machine`) reads a
task spec (``design/specs/*_press.toml``: stroke, dwell, cycle rate, process
load, key points, which parameters are free and their bounds), solves the
co-design with IPOPT from several seeded starts (exact derivatives from the
derived model, ``codegen/casadi_model.py``), optimises the direct-drive
baseline with the same tool, and proves the optimum on the verified C: the
gate on its parameter file and the C loop (CV slip motor with the chosen
flywheel, servo under sliding mode, process load) for several cycles.

Modules, one job each: ``spec`` (the TOML task spec), ``composition``
(bar + counterweights -> link mass, mass centre, inertia), ``model``
(the CasADi Functions, cached on disk), ``variables`` (decision vector ->
parameter vector and motions), ``problem`` (the NLP, multi-start, dense
re-check), ``proof`` (parameter file, scenario, gate, C loop), ``figures``,
``report`` and ``run`` (the pipeline).
"""

from __future__ import annotations


def design_machine(spec, out, progress=None, libs=None):
    """Run the whole co-design of ``spec`` (a path or a loaded Spec) into folder ``out``; returns design.json's dict."""
    from .run import design_machine as _run

    return _run(spec, out, progress=progress, libs=libs)


__all__ = ["design_machine"]
