"""``hmgen sim run`` on absurd input: one line on stderr and exit 2 before
any work, or (where only the run can tell) a faulting case, exit 3 -- never a
traceback (issue 26, item 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hmgen.runtime.errors import InvalidScenarioError
from hmgen.runtime.textfile import read_text
from tests.sim.scenario_copy import PARAMS, REPO, gated, scenario_text

BIG_INT = "1" + "0" * 330  # a TOML integer no double holds


@pytest.fixture(scope="module")
def sc(sim_env):
    return gated(sim_env, "slidercrank")


def _run(paths, scenario, out, *extra):
    cmd = [sys.executable, "-m", "hmgen", "sim", "run", str(scenario), "--out", str(out), "--no-figures",
           "--lib", str(paths.lib), "--hmsim", str(paths.hmsim), "--generated", str(paths.generated),
           "--stamp", str(paths.stamp), *map(str, extra)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=300)


def _one_line(r, code, *words):
    assert r.returncode == code, r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip() and not x.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize("edits, key", [
    ({"horizon": "1e300", "dt": "1e-300"}, "simulation.horizon"),
    ({"horizon": BIG_INT}, "simulation.horizon"),
    ({"rate": "1e300"}, "trajectory.u1.rate"),
    ({"omega": "[1e200]"}, "trajectory.u1.omega[0]"),
    ({"q_offset": f"[{BIG_INT}]"}, "initial.q_offset[0]"),
    ({"substeps": "1000000000"}, "simulation.substeps"),
    ({"substeps": str(2**40)}, "simulation.substeps"),
])
def test_absurd_scenario_values_are_refused_naming_the_key(sc, tmp_path, edits, key):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text("slidercrank", horizon="0.01", **{k: v for k, v in edits.items() if k != "horizon"})
                    if "horizon" not in edits else scenario_text("slidercrank", **edits), encoding="utf-8")
    r = _run(sc, path, tmp_path / "out")
    _one_line(r, 2, key)
    assert not (tmp_path / "out").exists()


def test_absurd_substeps_refusal_gives_time_and_memory(sc, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text("slidercrank", horizon="0.01", substeps="1000000000"), encoding="utf-8")
    r = _run(sc, path, tmp_path / "out")
    _one_line(r, 2, "simulation.substeps", " h ", "memory")


def test_parameter_too_large_for_a_double_is_refused_naming_it(sc, tmp_path):
    p = tmp_path / "p.toml"
    p.write_text((PARAMS / "slidercrank.toml").read_text().replace("mr1 = 0.5 ", f"mr1 = {BIG_INT} "))
    s = tmp_path / "s.toml"
    s.write_text(scenario_text("slidercrank", horizon="0.01"))
    r = _run(sc, s, tmp_path / "out", "--params", f"plant={p}")
    _one_line(r, 2, "mr1", "too large")


@pytest.mark.parametrize("content, words", [
    (b"\x7fELF\x02\x01\x01\x00\x00\x00\x00\xff\xfe", ("not UTF-8",)),
    ("# caf\u00e9\n".encode("latin-1"), ("not UTF-8", "Latin-1", "line 1")),
])
def test_binary_or_latin1_scenario_is_refused_in_one_line(sc, tmp_path, content, words):
    path = tmp_path / "s.toml"
    path.write_bytes(content + scenario_text("slidercrank", horizon="0.01").encode())
    _one_line(_run(sc, path, tmp_path / "out"), 2, *words)


def test_a_device_is_refused_without_reading_it(sc, tmp_path):
    _one_line(_run(sc, "/dev/zero", tmp_path / "out"), 2, "/dev/zero", "not a regular file")


def test_text_input_larger_than_the_cap_is_refused(tmp_path):
    p = tmp_path / "big.toml"
    p.write_text("# " + "x" * 5000 + "\n")
    with pytest.raises(InvalidScenarioError, match="larger than"):
        read_text(p, "scenario", InvalidScenarioError, max_bytes=4096)
    assert read_text(p, "scenario", InvalidScenarioError, max_bytes=8192).startswith("# x")


def test_scenario_saved_with_a_utf8_bom_runs(sc, tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(b"\xef\xbb\xbf" + scenario_text("slidercrank", horizon="0.01").encode())
    r = _run(sc, path, tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["complete"] is True


def test_measured_csv_that_is_a_folder_is_refused_before_the_run(sc, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(scenario_text("slidercrank", horizon="0.01"))
    (tmp_path / "dir").mkdir()
    r = _run(sc, path, tmp_path / "out", "--measured-csv", tmp_path / "dir", "--measured-case", "ct_exact")
    _one_line(r, 2, "--measured-csv", "folder")
    assert not (tmp_path / "out").exists()
    assert "ct_exact" not in r.stdout  # refused before the first case ran


@pytest.mark.parametrize("edits, params", [
    ({"Kp": "[1e300]"}, None),                       # an absurd gain drives the plant out
    ({}, ("ell = 0.2 ", "ell = 0.02 ")),             # rod shorter than the crank
    ({}, ("r = 0.05 ", "r = 1e300 ")),               # huge length
])
def test_what_only_the_run_can_tell_faults_as_a_case(sc, tmp_path, edits, params):
    s = tmp_path / "s.toml"
    s.write_text(scenario_text("slidercrank", horizon="0.2", **edits))
    extra = []
    if params:
        p = tmp_path / "p.toml"
        text = (PARAMS / "slidercrank.toml").read_text()
        assert params[0] in text
        p.write_text(text.replace(params[0], params[1]))
        extra = ["--params", f"plant={p}", "--params", f"true={p}"]
    r = _run(sc, s, tmp_path / "out", *extra)
    _one_line(r, 3, "incomplete")
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["complete"] is False


def test_huge_finite_mass_writes_a_report(sc, tmp_path):
    s = tmp_path / "s.toml"
    s.write_text(scenario_text("slidercrank", horizon="0.05"))
    p = tmp_path / "p.toml"
    p.write_text((PARAMS / "slidercrank.toml").read_text().replace("ms = 0.4 ", "ms = 1e308 "))
    r = _run(sc, s, tmp_path / "out", "--params", f"plant={p}", "--params", f"true={p}")
    assert r.returncode in (0, 3) and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "out" / "report.md").stat().st_size > 0
