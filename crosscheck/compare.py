"""Run every check of the paper's items against the derived model.

Each check judges one paper item on its own: quantities the item uses but
another equation defines are filled with their *correct* values (the
model's), so an error is reported where it is made, not where it is
inherited.  Comparisons are numerical at consistent states
(:mod:`crosscheck.sampling`) and symbolic where SymPy decides it quickly.

Entry points: :func:`run` (all checks -> list of result dicts, in the
paper's order) and :func:`recheck` (re-evaluate one reported counterexample).
Both take a :class:`crosscheck.context.Context` (``context.build()``).
"""

from __future__ import annotations

from . import control, dynamics, kinematics, properties, roles  # noqa: F401  (each registers its checks)
from .core import CHECKS, Check
from .sampling import run_states
from .verdict import DISAGREES


class UnknownItemError(KeyError):
    pass


def checks(ids) -> dict[str, Check]:
    """The check of every item in ``ids``; an item without one (or a check without an item) is an error."""
    missing = [i for i in ids if i not in CHECKS]
    if missing:
        raise UnknownItemError(f"no check for paper item(s) {missing}")
    return {i: CHECKS[i] for i in ids}


def entry(ctx, id_: str, chk: Check, res: dict) -> dict:
    """The report entry of one item from its check's result."""
    res = dict(res)
    pr = ctx.equations[id_]
    out = {"id": id_, "cite": pr.cite, "printed": pr.printed}
    if pr.reading:
        out["reading"] = pr.reading
    out["status"] = res.pop("status")
    out["finding"] = chk.finding_disagree if out["status"] == DISAGREES else chk.finding_agree
    if chk.condition:
        out["condition"] = chk.condition
    corrected = res.pop("corrected", chk.corrected)
    if out["status"] == DISAGREES and corrected:
        out["corrected"] = corrected
    if chk.library:
        out["library_function"] = chk.library
    out.update(res)
    return out


def run(ctx, ids=None) -> list[dict]:
    """Run the checks of ``ids`` (default: every transcribed item) at the context's sampled states."""
    ids = tuple(ids or ctx.equations)
    unmatched = sorted(set(CHECKS) - set(ctx.equations))
    if unmatched:
        raise UnknownItemError(f"checks for items that are not transcribed: {unmatched}")
    states = run_states(ctx)
    return [entry(ctx, id_, chk, chk.run(ctx, states)) for id_, chk in checks(ids).items()]


def recheck(ctx, id_: str, cex: dict, fb=None):
    """Re-evaluate the counterexample ``cex`` of item ``id_`` (with the compiled library ``fb`` where it applies)."""
    return checks([id_])[id_].recheck(ctx, cex, fb=fb)
