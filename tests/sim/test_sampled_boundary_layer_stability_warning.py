"""``hmgen sim run`` warns, one line on stderr, when a sampled sat(s/phi)
case breaks the discrete boundary-layer condition dt Ks_i (D^-1)_ii / phi < 2
(generated/fivebar/fivebar.h, the sliding-mode comment): at 1 kHz the
paper's phi = 0.2 rad/s does, phi = 2 rad/s does not, and the paper's own
10 kHz with phi = 0.2 does not either."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.scenario_text import paper_text
from hmgen.sim.cloop import REPO
from hmgen.runtime.binding import Library
from hmgen.sim.run import boundary_layer_ratios, desired_path
from hmgen.sim.scenario import load_scenario

CASE = "smc_estimated_boundary_layer"


def _scenario(tmp_path, dt: float, phi: float, horizon: float = 0.05):
    text = paper_text(horizon=horizon)
    text = text[: text.index("\n[study]")]
    assert "dt = 1.0e-4 " in text and "\nphi = 0.2 " in text, "paper.toml layout changed; update this edit"
    text = text.replace("dt = 1.0e-4 ", f"dt = {dt!r} ").replace("\nphi = 0.2 ", f"\nphi = {phi!r} ")
    path = tmp_path / f"dt{dt}_phi{phi}.toml"
    path.write_text(text)
    return path


def _cli(env, scenario, out):
    p = env.paths
    cmd = [sys.executable, "-m", "hmgen.sim", "run", str(scenario), "--out", str(out), "--no-figures",
           "--lib", str(p.lib), "--hmsim", str(p.hmsim), "--generated", str(p.generated), "--stamp", str(p.stamp)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300)


def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if "boundary layer" in line]


def test_1khz_with_the_papers_phi_warns_once_naming_the_case(env, tmp_path):
    r = _cli(env, _scenario(tmp_path, 1.0e-3, 0.2), tmp_path / "out")
    assert r.returncode == 0, r.stderr
    lines = _warnings(r.stderr)
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("warning: case " + CASE + ":"), lines
    assert "q1" in lines[0] and "q2" in lines[0] and "< 2" in lines[0]
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("dt, phi", [(1.0e-3, 2.0), (1.0e-4, 0.2)])
def test_a_stable_boundary_layer_gives_no_warning(env, tmp_path, dt, phi):
    r = _cli(env, _scenario(tmp_path, dt, phi), tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert _warnings(r.stderr) == [], r.stderr


def test_the_ratio_uses_the_plants_inverse_inertia_along_the_path(env, tmp_path):
    """paper.toml's comment: the plant's (D^-1)_ii along the path reaches ~530
    and ~410 1/(kg m^2); so at 1 kHz, Ks = (2, 8) N m and phi = 0.2 rad/s the
    ratios are about 5.3 and 16.4."""
    sc = load_scenario(_scenario(tmp_path, 1.0e-3, 0.2, horizon=4.0))
    fb = Library(env.paths.lib, env.paths.generated / "fivebar_meta.json")
    r = boundary_layer_ratios(fb, sc, desired_path(fb, sc))
    assert set(r) == {CASE}
    assert r[CASE][0] == pytest.approx(1e-3 * 2.0 * 530 / 0.2, rel=0.1)
    assert r[CASE][1] == pytest.approx(1e-3 * 8.0 * 410 / 0.2, rel=0.1)
