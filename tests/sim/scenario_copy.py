"""A packaged scenario as text with absolute model paths and edits (test helper)."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "sim" / "scenarios"
PARAMS = REPO / "params"
# The scenario each mechanism ships with.
SCENARIO_OF = {"fivebar": "paper", "sevenbar": "sevenbar", "slidercrank": "slidercrank", "fourbar": "fourbar"}


def scenario_text(name: str, **edits) -> str:
    """``sim/scenarios/<name>.toml`` with model paths made absolute and, for each
    ``key=value`` in ``edits``, the first line ``key = ...`` replaced by
    ``key = value`` (value written as TOML text)."""
    text = (SCENARIOS / f"{name}.toml").read_text(encoding="utf-8")
    text = text.replace('"../../params/', f'"{PARAMS}/')
    for key, value in edits.items():
        text, n = re.subn(rf"(?m)^{re.escape(key)}\s*=.*$", f"{key} = {value}", text, count=1)
        assert n == 1, f"{name}.toml has no line {key} = ..."
    return text


def gated(sim_env, name: str):
    """``sim_env(name).paths``, with the gate's stamp also beside the C loop.

    The loop refuses to run without the stamp next to its library; where the
    session compiled the loop into a temp folder next to make's gated build,
    the stamp the gate wrote for those same sources is copied beside it
    (a copy of the gate's stamp, never a new one)."""
    import shutil

    from hmgen.runtime.stamp import stamp_beside

    p = sim_env(name).paths
    beside = stamp_beside(p.hmsim, name)
    if not beside.exists():
        shutil.copy2(p.stamp, beside)
    return p
