"""sim/animate.py on a small synthetic five-bar run folder: the drawn output
point is where the library's output kinematics puts it, the GIF has the
asked frames, and bad folders or cases are refused."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hmgen.sim import animate
from hmgen.runtime.binding import library
from hmgen.runtime.params import load_params

REPO = Path(__file__).resolve().parents[2]
PARAMS = REPO / "params/table1.toml"


@pytest.fixture()
def run_dir(tmp_path):
    t = np.linspace(0.0, 2.0, 41)
    q = np.column_stack([math.pi / 8 + 1.5 * t, 0.6 * np.sin(0.5 * math.pi * t)])
    np.savez(tmp_path / "trajectories.npz", **{"ct.time": t, "ct.q": q, "ct.tau": np.column_stack([np.sin(t), np.cos(t)])})
    (tmp_path / "metrics.json").write_text(json.dumps({
        "mechanism": {"name": "fivebar"}, "plant": {"mode": 1},
        "parameter_files": {"plant": {"path": str(PARAMS)}}}))
    return tmp_path


def test_drawn_output_point_is_the_library_output_point(run_dir):
    run = animate.load_run(run_dir)
    idx = animate.frames_of(run, 5)
    _, track, name = animate.configurations(run, idx)
    lib = library("fivebar")
    p = load_params(PARAMS, "fivebar")
    z = np.zeros(2)
    expected = np.array([lib.output_kinematics(p, 1, run["q"][i], z, z)[0] for i in idx])
    assert name == "P3"
    assert np.max(np.abs(track - expected)) < 1e-12


def test_gif_has_the_asked_frames(run_dir):
    from PIL import Image
    out = run_dir / "a.gif"
    assert animate.main([str(run_dir), "--out", str(out), "--frames", "6"]) == 0
    assert Image.open(out).n_frames == 6


def test_unknown_case_and_missing_folder_are_refused(run_dir, tmp_path, capsys):
    assert animate.main([str(run_dir), "--case", "nope"]) == 2
    assert "no case 'nope'" in capsys.readouterr().err
    assert animate.main([str(tmp_path / "empty")]) == 2
    assert "not a run folder" in capsys.readouterr().err
