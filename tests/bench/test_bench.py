"""`python -m hmgen.bench --quick` runs and writes a complete report.

Timings are never asserted: the machine is shared and the quick mode's
numbers mean little.  The test checks that every section is present, every
ratio is finite and every alternative agreed with the library (each timing
function checks that before it times).  MuJoCo rows are skipped, with the
reason in the report, when mujoco is not importable; Pinocchio likewise
when the pin wheel (and cmeel-eigen) are not installed.
"""

from __future__ import annotations

import json
import math
import subprocess

import pytest

from hmgen.codegen import cbuild
from tests.conftest import LIB, REPO

# Slow (a quick benchmark run, ~1 min): `make test-slow`, which CI runs.
pytestmark = pytest.mark.slow


def _mujoco_importable() -> bool:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    if not LIB.exists():
        pytest.skip(f"{LIB} missing: run `make lib`")
    if LIB != REPO / "build" / "libfivebar.so":
        pytest.skip("the benchmark measures build/libfivebar.so only")
    paths = cbuild.paths()
    subprocess.run(["make", "-s", "build/bench_c", "build/bench_c_raw", str(paths.batch.relative_to(REPO)),
                    str(paths.hmsim.relative_to(REPO))], cwd=REPO, check=True)
    from hmgen.bench.__main__ import run

    out = tmp_path_factory.mktemp("bench")
    res = run(out, quick=True, skip_mujoco=not _mujoco_importable(), log=lambda *a: None)
    return out, res


def test_quick_benchmark_writes_json_and_report(quick_run):
    out, res = quick_run
    assert json.loads((out / "bench.json").read_text())["quick"] is True
    text = (out / "report.md").read_text()
    from hmgen.bench.report import SECTIONS

    for s in SECTIONS:
        assert f"## {s}" in text, s
    assert res["machine"]["cpu"] in text and res["machine"]["compiler"] in text


def test_every_c_kernel_and_every_ratio_is_finite(quick_run):
    _, res = quick_run
    from hmgen.bench.report import C_FUNCS

    for f in C_FUNCS:
        assert math.isfinite(res["c"][f]["median"]) and res["c"][f]["median"] > 0, f
    assert res["ratios"]
    for name, row in res["ratios"].items():
        assert row and all(math.isfinite(v) and v > 0 for v in row.values()), name
    for t in res["targets"]:
        assert math.isfinite(t["value"]), t


def test_mujoco_model_matches_our_dynamics(quick_run):
    _, res = quick_run
    if res["mujoco_skipped"]:
        pytest.skip(res["mujoco_skipped"])
    a = res["baselines"]["MuJoCo mj_inverse / mj_forward (Python loop)"]["agreement"]
    # Inverse dynamics: the same quantity (constraint force projected out).
    assert a["inverse_max_rel"] < 1e-10
    # Forward dynamics: limited by MuJoCo's soft loop constraint.
    assert a["forward_max_rel"] < 1e-3
    cl = res["closed_loop"]["mujoco"]["python_loop"]
    assert cl["max_abs_diff_vs_ours"] < 1e-3


def test_mujoco_peer_rows_agree_and_run_in_one_process(quick_run):
    _, res = quick_run
    if res["mujoco_skipped"]:
        pytest.skip(res["mujoco_skipped"])
    mj = res["peers"]["mujoco"]
    for key in ("defaults/cycle", "defaults/fixed", "stiff/cycle", "stiff/fixed"):
        row = mj[key]
        assert row["agreement"]["inverse_max_rel"] < 1e-10, key
        # the loop is one equality constraint: 3 rows, whatever the settings
        assert row["nefc"] == 3, key
        assert row["ours"]["model_inverse"]["median"] > 0 and row["inverse_dynamics"]["median"] > 0
        assert all(math.isfinite(v) and v > 0 for v in row["same_process_ratios"].values()), key
    # the default impedance is softer: its forward dynamics agree less well
    assert mj["defaults/cycle"]["agreement"]["forward_max_rel"] > mj["stiff/cycle"]["agreement"]["forward_max_rel"]


def test_pinocchio_agrees_and_its_caveats_show(quick_run):
    _, res = quick_run
    if res["pinocchio_skipped"]:
        pytest.skip(res["pinocchio_skipped"])
    pn = res["peers"]["pinocchio"]
    assert pn["agreement"]["inverse_max_rel"] < 1e-12 and pn["agreement"]["forward_max_rel"] < 1e-12
    assert pn["body_order"] == ["link1", "link3", "link2", "link4"]
    cv = pn["caveats"]
    # Pinocchio's default mu = 0 factorises the rank-deficient 3D point constraint: NaN
    assert cv["mu_zero"]["forward_nan"] == pn["agreement"]["n_states"]
    # the description's (breadth-first) body order gives wrong accelerations without an error
    assert cv["described_order"]["forward_nan"] == 0 and cv["described_order"]["forward_max_rel"] > 1e-3


def test_closed_loop_qdep_variants_keep_the_states(quick_run):
    _, res = quick_run
    qv = res["closed_loop"]["qdep_variants"]
    assert [v["qdep_every"] for v in qv.values()][0] == 1
    assert all(v["relative_to_every_sample"] > 0 for v in qv.values())


def test_report_leaves_a_place_for_the_batch_scaling_table(quick_run):
    out, res = quick_run
    text = (out / "report.md").read_text()
    assert "## Batch scaling" in text and "bench/batch_scaling.py" in text
    # a loaded machine is said to be loaded
    assert ("Preliminary numbers" in text) == (res["machine"]["load_average_at_start"][0]
                                               >= 0.5 * res["machine"]["cores"])
