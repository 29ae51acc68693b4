"""sim/design.py: IPOPT converges from the servo at rest on a small
problem, its motion is feasible when checked with the C library, and it is
no worse than plain inverse kinematics; bad specs are refused by key."""

import json
from pathlib import Path

import pytest

from hmgen.design import motion as design

REPO = Path(__file__).resolve().parents[2]
SPEC = REPO / "design/specs/fivebar_dwell.toml"


def _small_spec(tmp_path, **changes):
    text = SPEC.read_text().replace('"../../params/', f'"{REPO / "params"}/')
    text = text.replace("nodes = 120", "nodes = 30")
    for old, new in changes.items():
        text = text.replace(old, new)
    path = tmp_path / "spec.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("design")
    assert design.main([str(_small_spec(d)), "--out", str(d / "out")]) == 0
    return json.loads((d / "out" / "design.json").read_text()), d / "out"


def test_converges_from_rest_and_is_feasible_in_the_c_library(result):
    r, _ = result
    assert r["solver"]["success"]
    assert r["optimised"]["violation"] < 1e-6
    assert r["optimised"]["output_error"] <= 1e-3 + 1e-6


def test_optimum_is_no_worse_than_inverse_kinematics(result):
    # inverse kinematics meets the law exactly, so it is feasible: the
    # optimum's objective cannot exceed it beyond discretisation differences
    r, _ = result
    assert r["optimised"]["rms_torque"] <= r["baseline"]["rms_torque"] * (1 + 1e-3)
    assert r["baseline"]["output_error"] < 1e-9


def test_writes_report_and_figure(result):
    _, out = result
    assert "Solve_Succeeded" in (out / "design.md").read_text()
    assert (out / "design.png").stat().st_size > 0


@pytest.mark.parametrize("old,new,key", [
    ('axis = "y"', 'axis = "z"', "axis"),
    ("tolerance = 1.0e-3", "tolerance = -1.0", "tolerance"),
    ('objective = "rms_torque"', 'objective = "speed"', "objective"),
    ("dwell = [3.0, 4.0]", "dwell = [4.0, 3.0]", "dwell"),
    ("joint = 1 ", "joint = 3 ", "joint"),
])
def test_bad_spec_is_refused_naming_the_key(tmp_path, capsys, old, new, key):
    path = _small_spec(tmp_path, **{old: new})
    assert design.main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]


def test_missing_spec_file_is_refused(tmp_path, capsys):
    assert design.main([str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert "none.toml" in capsys.readouterr().err
