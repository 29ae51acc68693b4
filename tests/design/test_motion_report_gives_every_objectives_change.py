"""``hmgen design`` reports every objective's change against inverse
kinematics - rms torque, peak torque, energy per cycle - each with its sign,
in design.md and the printed line, not only the optimised one (an rms
optimum that costs energy says so)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from hmgen.design import motion as design

REPO = Path(__file__).resolve().parents[2]
SPEC = REPO / "design/specs/fivebar_dwell.toml"
NAMES = {"rms_torque": "rms torque", "peak_torque": "peak torque", "energy": "energy per cycle"}


def small_spec(tmp_path: Path) -> Path:
    text = SPEC.read_text().replace('"../../params/', f'"{REPO / "params"}/')
    assert "nodes = 120" in text and "\n[closed_loop]" in text, "fivebar_dwell.toml layout changed; update this edit"
    text = text.replace("nodes = 120", "nodes = 30")
    text = text[: text.index("\n[closed_loop]")]  # the open-loop design only
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    d = tmp_path_factory.mktemp("design_change")
    out = d / "out"
    import contextlib
    import io

    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        assert design.main([str(small_spec(d)), "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "design.json").read_text()), (out / "design.md").read_text(), buf.getvalue()


def _signed(text: str, name: str) -> float:
    m = re.search(re.escape(name) + r" ([+-]\d+\.\d) %", text)
    assert m, f"no signed change for {name!r} in {text!r}"
    return float(m.group(1))


@pytest.mark.parametrize("key", list(NAMES))
def test_each_objectives_change_is_reported_with_its_sign(designed, key):
    r, md, printed = designed
    # the change from the table's own two rows, not from the code's change record
    want = 100 * (r["optimised"][key] / r["baseline"][key] - 1)
    for where, text in (("design.md", md), ("printed line", printed)):
        got = _signed(text, NAMES[key])
        assert abs(got - want) <= 0.051, f"{where}: {NAMES[key]} {got:+.1f} % vs {want:+.2f} %"


def test_the_optimised_objective_is_marked_and_falls(designed):
    r, md, printed = designed
    assert "rms torque" in printed and "(optimised)" in printed
    assert _signed(md, "rms torque") <= 0.0


def test_a_rising_objective_is_named(designed):
    r, md, _ = designed
    rising = [NAMES[k] for k in NAMES if r["optimised"][k] > r["baseline"][k] * (1 + 5e-4)]
    for name in rising:
        assert re.search(r"Rising:[^.]*" + re.escape(name), md), md
