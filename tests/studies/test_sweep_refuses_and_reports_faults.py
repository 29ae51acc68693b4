"""``hmgen sweep``: exit 3 when a run faults, an --out with foreign files
refused without --force, oversized sweeps refused before their run list is
built, a Dask scheduler with no workers times out (issue 26, item 3)."""

from __future__ import annotations

import functools
import json
import sys
import time
import types

import pytest

from hmgen.runtime.errors import HmgenError
from hmgen.studies import sweep as sweep_mod
from hmgen.studies.sweeping import execute
from hmgen.studies.sweeping.spec import InvalidSweepError, load_sweep
from tests.sim.scenario_copy import SCENARIOS, gated


def _sweep(tmp_path, body, case="ct_exact", scenario="slidercrank"):
    p = tmp_path / "sweep.toml"
    p.write_text(f'scenario = "{SCENARIOS / (scenario + ".toml")}"\ncases = ["{case}"]\nseed = 1\n'
                 f"[simulation]\nhorizon = 0.01\n{body}", encoding="utf-8")
    return p


@pytest.fixture
def main(sim_env, monkeypatch):
    """studies.sweep.main on the gate-verified slider-crank of this session."""
    monkeypatch.setattr(sweep_mod, "run_sweep", functools.partial(sweep_mod.run_sweep,
                                                                  paths=gated(sim_env, "slidercrank")))
    return sweep_mod.main


def test_sweep_with_a_faulting_run_exits_3(main, tmp_path, capsys):
    path = _sweep(tmp_path, "[grid]\nKp = [[400.0], [1e300]]\n")
    rc = main([str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 3, err
    assert "1 of 2 runs faulted" in err and "Traceback" not in err
    assert (tmp_path / "o" / "results.csv").exists()


def test_sweep_whose_runs_are_all_ok_exits_0(main, tmp_path, capsys):
    path = _sweep(tmp_path, "[grid]\nKp = [[400.0], [100.0]]\n")
    assert main([str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--no-figures"]) == 0


def test_out_holding_other_files_is_refused_without_force(main, tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "timing.json").write_text("mine\n")
    path = _sweep(tmp_path, "[grid]\nKp = [[400.0]]\n")
    rc = main([str(path), "--out", str(out), "--workers", "1", "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and "--force" in err and err.count("\n") == 1, err
    assert (out / "timing.json").read_text() == "mine\n"
    assert sorted(p.name for p in out.iterdir()) == ["timing.json"]
    assert main([str(path), "--out", str(out), "--workers", "1", "--no-figures", "--force"]) == 0
    assert json.loads((out / "timing.json").read_text())["runs"] == 1


@pytest.mark.parametrize("body, key", [
    ("[uncertainty]\nlevels = [0.1]\ndraws = 1000000000\n", "uncertainty"),
    ("[grid]\nKp = [" + ", ".join(f"[{k}.0]" for k in range(1, 3001)) + "]\n"
     "Kv = [" + ", ".join(f"[{k}.0]" for k in range(1, 3001)) + "]\n", "grid"),
    ("[grid]\ndt = [1e-9]\n", "grid.dt"),
])
def test_oversized_sweep_is_refused_before_building_its_run_list(tmp_path, body, key):
    if key == "grid.dt":
        body = body.replace("[grid]", "[simulation]\nhorizon = 10.0\n[grid]")
        path = tmp_path / "sweep.toml"
        path.write_text(f'scenario = "{SCENARIOS / "slidercrank.toml"}"\ncases = ["ct_exact"]\nseed = 1\n{body}')
    else:
        path = _sweep(tmp_path, body)
    t0 = time.perf_counter()
    with pytest.raises(InvalidSweepError) as info:
        load_sweep(path)
    assert time.perf_counter() - t0 < 30
    assert key in str(info.value) and ("available" in str(info.value) or "refused beyond" in str(info.value))


def test_dask_scheduler_without_workers_times_out_naming_it(monkeypatch):
    class Client:
        def __init__(self, address, timeout=None):
            self.address = address

        def wait_for_workers(self, n, timeout=None):
            assert timeout is not None and timeout > 0, "an unbounded wait"
            raise TimeoutError("no workers")

        def map(self, *a, **k):
            raise AssertionError("tasks submitted to a scheduler with no workers")

        def close(self):
            pass

    fake = types.ModuleType("distributed")
    fake.Client, fake.as_completed = Client, lambda futs: iter(futs)
    monkeypatch.setitem(sys.modules, "distributed", fake)
    monkeypatch.setattr(execute, "dask_available", lambda: None)
    with pytest.raises(HmgenError, match=r"tcp://10\.0\.0\.1:8786.*no workers"):
        execute.execute(None, [object()], dask="tcp://10.0.0.1:8786")
