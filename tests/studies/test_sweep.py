"""Sweeps (studies.sweep): the file's rules, the draws, the table, resume, and workers that do not change results."""

from __future__ import annotations

import io
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from hmgen.studies.sweep import main, run_sweep
from hmgen.studies.sweeping.execute import dask_available
from hmgen.studies.sweeping.figures import read_table
from hmgen.studies.sweeping.spec import InvalidSweepError, load_sweep
from hmgen.studies.sweeping.table import PARTIAL

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "sim" / "scenarios" / "paper.toml"

TINY = f"""
scenario = "{PAPER}"
cases = ["ct_estimated", "smc_estimated_boundary_layer"]
seed = 11
[simulation]
horizon = 0.05
[grid]
dt = [1.0e-4, 2.5e-4]
[uncertainty]
levels = [0.0, 0.3]
draws = 3
"""


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def quiet_run(path, out, figures=False, **kw):
    return run_sweep(path, out, stream=io.StringIO(), figures=figures, **kw)


# ------------------------------------------------------------------ the file
HEAD = f'scenario = "{PAPER}"\ncases = ["ct_estimated"]\nseed = 1\n'


@pytest.mark.parametrize("text, key", [
    ('scenario = "nope.toml"\n', "scenario"),
    (f'scenario = "{PAPER}"\ncases = ["ct_estimated", "no_such_case"]\n', "cases[1]"),
    (HEAD + "[grid]\nphi = [-0.1]\n", "grid.phi[0]"),
    (HEAD + "[grid]\nKp = [[1.0]]\n", "grid.Kp[0]"),
    (HEAD + "[grid]\ndt = [3.0e-4]\n[simulation]\nhorizon = 0.001\n", "grid.dt[0]"),
    (HEAD + "[grid]\nspeed = [1]\n", "grid.speed"),
    (HEAD + '[uncertainty]\nlevels = [0.1]\ndraws = 2\ndistribution = "cauchy"\n', "uncertainty.distribution"),
    (HEAD + "[uncertainty]\nlevels = [0.1]\ndraws = 0\n", "uncertainty.draws"),
    (HEAD + '[uncertainty]\nlevels = [0.1]\ndraws = 2\nparameters = ["L9"]\n', "uncertainty.parameters[0]"),
    (HEAD + "[labels]\nsmc_estimated = 'x'\n", "labels.smc_estimated"),
])
def test_invalid_sweep_names_the_key(tmp_path, text, key):
    with pytest.raises(InvalidSweepError, match=re.escape(key) + ":"):
        load_sweep(write(tmp_path, text))


def test_uncertainty_needs_a_seed(tmp_path):
    with pytest.raises(InvalidSweepError, match="seed: missing"):
        load_sweep(write(tmp_path, f'scenario = "{PAPER}"\n[uncertainty]\nlevels = [0.1]\ndraws = 2\n'))


def test_run_count_is_the_product_of_the_axes(tmp_path):
    # Per case: dt (2) x [phi (3), sliding mode only] x levels; level 0 has one draw, 0.1 and 0.2 have 4.
    sweep, _ = load_sweep(write(tmp_path, f"""
scenario = "{PAPER}"
cases = ["ct_estimated", "smc_estimated_boundary_layer"]
seed = 3
[simulation]
horizon = 0.01
[grid]
dt = [1.0e-4, 5.0e-4]
phi = [0.0, 0.2, 0.5]
[uncertainty]
levels = [0.0, 0.1, 0.2]
draws = 4
"""))
    per_level = 1 + 4 + 4
    assert len(sweep.runs) == 2 * per_level + 2 * 3 * per_level
    smc = [r for r in sweep.runs if r.controller == "sliding_mode"]
    assert {(r.gains["phi"], r.boundary_layer) for r in smc} == {(0.0, False), (0.2, True), (0.5, True)}
    assert [r.index for r in sweep.runs] == list(range(len(sweep.runs)))


def test_uniform_estimate_stays_within_its_level_and_keeps_gravity(tmp_path):
    sweep, sc = load_sweep(write(tmp_path, TINY))
    names = sweep.param_names
    g = names.index("g")
    for r in sweep.runs:
        rel = np.array(r.p_model) / sc.p_plant - 1.0
        assert rel[g] == 0.0
        assert np.all(np.abs(rel) <= r.level + 1e-15)
        if r.level == 0.0:
            assert r.p_model == tuple(sc.p_plant)
        else:
            assert np.max(np.abs(rel)) > 0.5 * r.level  # 17 uniform draws: one is far from 0


def test_draw_depends_only_on_seed_and_draw_index(tmp_path):
    # The documented derivation: draw k uses default_rng([seed, k]).uniform(-1, 1) for the perturbed parameters,
    # whatever the case, the grid point, the level or how many draws the sweep has.
    sweep, sc = load_sweep(write(tmp_path, TINY))
    small, _ = load_sweep(write(tmp_path, TINY.replace("draws = 3", "draws = 1").replace("levels = [0.0, 0.3]",
                                                                                         "levels = [0.3]"), "b.toml"))
    k = [i for i, n in enumerate(sweep.param_names) if n != "g"]
    for r in sweep.runs:
        if r.level:
            u = np.random.default_rng([11, r.draw]).uniform(-1.0, 1.0, len(k))
            want = sc.p_plant.copy()
            want[k] = sc.p_plant[k] * (1.0 + 0.3 * u)
            np.testing.assert_array_equal(r.p_model, want)
    first = {r.p_model for r in sweep.runs if r.draw == 0 and r.level}
    assert first == {r.p_model for r in small.runs}


def test_normal_draws_use_the_level_as_relative_spread(tmp_path):
    text = TINY.replace("draws = 3", 'draws = 400\ndistribution = "normal"').replace("[grid]\ndt = [1.0e-4, 2.5e-4]",
                                                                                   "")
    text = text.replace('cases = ["ct_estimated", "smc_estimated_boundary_layer"]', 'cases = ["ct_estimated"]')
    sweep, sc = load_sweep(write(tmp_path, text))
    rel = np.array([np.array(r.p_model) / sc.p_plant - 1.0 for r in sweep.runs if r.level])[:, :-1]
    # 400 x 17 standard normals scaled by 0.3: the sample std is 0.3 to within a few per cent.
    assert abs(rel.std() / 0.3 - 1.0) < 0.03


# ------------------------------------------------------------------ running
@pytest.fixture(scope="module")
def reference(tmp_path_factory, sim_env):
    """The tiny sweep made by one worker: (sweep file, out folder, results.csv bytes)."""
    root = tmp_path_factory.mktemp("sweep-ref")
    path = write(root, TINY)
    out = root / "one"
    quiet_run(path, out, workers=1, paths=sim_env().paths, figures=True)
    return path, out, (out / "results.csv").read_bytes()


def test_rows_hold_inputs_metrics_and_status(reference, sim_env):
    path, out, _ = reference
    rows = read_table(out / "results.csv")
    sweep, _ = load_sweep(path)
    assert [int(r["run"]) for r in rows] == list(range(len(sweep.runs)))
    for r in rows:
        assert r["status"] == "ok", r["message"]
        # One sample per control period plus t = 0: the dt column is the one that ran.
        assert int(r["samples"]) == round(0.05 / float(r["dt"])) + 1
    assert (out / "fig_sweep_error.png").stat().st_size > 0 and (out / "summary.md").exists()
    try:
        import pyarrow.parquet as pq
    except ImportError:
        return
    t = pq.read_table(out / "results.parquet")
    assert t.num_rows == len(rows) and t.column_names == list(rows[0])
    assert t.column("rms_error_1").to_pylist() == [float(r["rms_error_1"]) for r in rows]


def test_row_equals_a_direct_run_of_its_inputs(reference, sim_env):
    # Re-run one perturbed sliding-mode row by hand, without studies.sweeping, from the table's own columns.
    from dataclasses import replace

    from hmgen.sim.metrics import case_metrics
    from hmgen.sim.run import open_loop
    from hmgen.sim.scenario import load_scenario

    _, out, _ = reference
    row = next(r for r in read_table(out / "results.csv")
               if r["controller"] == "sliding_mode" and r["level"] == "0.3" and r["dt"] == "0.00025")
    sc = load_scenario(PAPER)
    names = [k[len("model_"):] for k in row if k.startswith("model_")]
    p = np.array([float(row[f"model_{n}"]) for n in names])
    sc = replace(sc, dt=2.5e-4, horizon=0.05, nsteps=200)
    case = replace(sc.case("smc_estimated_boundary_layer"), p_model=p)
    m = case_metrics(sc, case, open_loop(sim_env().paths).run_case(sc, case))
    for stat in ("rms_error", "max_torque", "chattering"):
        assert [float(row[f"{stat}_{j}"]) for j in (1, 2)] == m[stat]


def test_results_identical_for_1_and_2_workers(reference, tmp_path, sim_env):
    path, _, want = reference
    quiet_run(path, tmp_path / "two", workers=2, paths=sim_env().paths)
    assert (tmp_path / "two" / "results.csv").read_bytes() == want


def test_results_identical_on_dask(reference, tmp_path, sim_env):
    why = dask_available()
    if why:
        pytest.skip(why)
    from distributed import LocalCluster

    path, _, want = reference
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        # The address, as --dask gets it: the sweep connects its own client.
        quiet_run(path, tmp_path / "dask", dask=cluster.scheduler_address, paths=sim_env().paths)
    assert (tmp_path / "dask" / "results.csv").read_bytes() == want


def test_resume_makes_only_the_missing_runs(reference, tmp_path, sim_env):
    path, done, want = reference
    out = tmp_path / "resumed"
    out.mkdir()
    shutil.copy(done / "sweep.json", out / "sweep.json")
    lines = want.decode().splitlines(keepends=True)
    # Interrupted after 5 rows, inside the last number of the 6th: every column is there, the value is wrong.
    (out / PARTIAL).write_text("".join(lines[:6]) + lines[6][:-4], encoding="utf-8")
    timing = quiet_run(path, out, workers=2, paths=sim_env().paths)
    assert timing["made_now"] == len(lines) - 1 - 5
    assert (out / "results.csv").read_bytes() == want
    assert not (out / PARTIAL).exists()


def test_out_holding_another_sweep_is_refused(reference, tmp_path, capsys):
    path, done, _ = reference
    other = write(tmp_path, TINY.replace("seed = 11", "seed = 12"))
    rc = main([str(other), "--out", str(done), "--workers", "1", "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "different sweep" in err


def test_invalid_sweep_exits_2_with_one_line(tmp_path, capsys):
    bad = write(tmp_path, f'scenario = "{PAPER}"\n[grid]\nspeed = [1]\n')
    rc = main([str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "grid.speed" in err


def test_failing_run_is_recorded_not_fatal(tmp_path, sim_env):
    # A normal spread of 300 % gives negative lengths and masses: the library refuses such an estimate.
    path = write(tmp_path, f"""
scenario = "{PAPER}"
cases = ["ct_estimated"]
seed = 5
[simulation]
horizon = 0.01
[uncertainty]
levels = [3.0]
draws = 4
distribution = "normal"
""")
    quiet_run(path, tmp_path / "o", workers=1, paths=sim_env().paths)
    rows = read_table(tmp_path / "o" / "results.csv")
    assert len(rows) == 4
    for r in rows:
        neg = any(float(v) <= 0 for k, v in r.items() if k.startswith("model_"))
        assert neg == (r["status"] != "ok"), r
        if neg:
            assert r["message"]
    assert any(r["status"] != "ok" for r in rows)


def test_controller_axis_takes_the_other_controllers_gains_from_the_base(tmp_path):
    # paper.toml's [controller.sliding_mode]: P = [100, 200], Ks = [2, 8], phi = 0.2 (> 0: boundary layer).
    sweep, _ = load_sweep(write(tmp_path, HEAD + '[grid]\ncontroller = ["computed_torque", "sliding_mode"]\n'))
    ct, smc = sweep.runs
    assert (ct.controller, ct.gains["Kp"], ct.gains["Kv"]) == ("computed_torque", (50.0, 100.0), (10.0, 40.0))
    assert (smc.controller, smc.boundary_layer) == ("sliding_mode", True)
    assert (smc.gains["P"], smc.gains["Ks"], smc.gains["phi"]) == ((100.0, 200.0), (2.0, 8.0), 0.2)
