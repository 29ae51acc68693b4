"""Every tool takes the packaged inputs by name, from any folder; `hmgen
scenarios` lists them all; each tool's --help names its `hmgen` command
(issue 26, item 4)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hmgen.runtime.errors import HmgenError
from tests.sim.scenario_copy import REPO

TOOLS = ["sim", "identify", "excite", "design", "servo-motion", "sweep", "cv-fluctuation", "identified-control",
         "hybrid-vs-direct", "crosscheck", "bench"]


def _hmgen(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hmgen", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.mark.parametrize("tool", TOOLS)
def test_help_names_the_hmgen_command(tool, tmp_path):
    r = _hmgen(tool, "--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: hmgen {tool} "), r.stdout.splitlines()[0]
    assert "python -m" not in r.stdout.splitlines()[0]


def test_scenarios_lists_design_specs_sweeps_and_parameter_sets(tmp_path):
    r = _hmgen("scenarios", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = [line.split("\t") for line in r.stdout.splitlines()]
    names = {row[0] for row in rows}
    for p in [*(REPO / "design" / "specs").glob("*.toml"), *(REPO / "studies" / "sweeps").glob("*.toml"),
              *(REPO / "sim" / "scenarios").glob("*.toml"), *(REPO / "params").glob("*.toml")]:
        assert p.stem in names, p
    for row in rows:
        assert (tmp_path / row[1]).is_file() if not row[1].startswith("/") else __import__("os").path.isfile(row[1])


def test_design_takes_a_packaged_spec_by_name_from_another_folder(tmp_path, monkeypatch, capsys):
    from hmgen.design import motion

    monkeypatch.chdir(tmp_path)
    seen = {}

    def stop(spec, out, **_):  # run also takes progress=
        seen["spec"] = spec
        raise HmgenError("stopped before the optimisation")

    monkeypatch.setattr(motion, "library", lambda name: None)
    monkeypatch.setattr(motion, "run", stop)
    assert motion.main(["fivebar_dwell", "--out", str(tmp_path / "o")]) == 2
    assert "stopped before the optimisation" in capsys.readouterr().err
    assert seen["spec"].mechanism == "fivebar"


def test_unknown_spec_name_lists_the_packaged_ones(tmp_path, monkeypatch, capsys):
    from hmgen.design import motion

    monkeypatch.chdir(tmp_path)
    assert motion.main(["no_such_spec", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "fivebar_dwell" in err and err.count("\n") == 1


@pytest.mark.parametrize("given", ["params/table1.toml", "table1", "table1.toml"])
def test_identify_takes_a_packaged_parameter_file_from_another_folder(given, tmp_path, monkeypatch):
    from hmgen.ident.identify import parser

    monkeypatch.chdir(tmp_path)
    args = parser().parse_args(["--data", "x.csv", "--geometry", given, "--out", "o"])
    assert (REPO / "params" / "table1.toml").samefile(args.geometry)


def test_a_file_given_as_a_path_wins_over_a_packaged_name(tmp_path, monkeypatch):
    from hmgen.runtime.packaged import resolve

    monkeypatch.chdir(tmp_path)
    (tmp_path / "table1").write_text("mine")
    assert resolve("table1", "params").resolve() == (tmp_path / "table1").resolve()
    assert str(resolve("nowhere.toml", "params")) == "nowhere.toml"


def test_sim_run_params_override_takes_a_packaged_name(sim_env, tmp_path):
    from tests.sim.scenario_copy import gated

    p = gated(sim_env, "slidercrank")
    from tests.sim.scenario_copy import scenario_text

    s = tmp_path / "s.toml"
    s.write_text(scenario_text("slidercrank", horizon="0.01"))
    r = _hmgen("sim", "run", s, "--out", tmp_path / "o", "--no-figures", "--params", "plant=slidercrank",
               "--lib", p.lib, "--hmsim", p.hmsim, "--generated", p.generated, "--stamp", p.stamp, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
