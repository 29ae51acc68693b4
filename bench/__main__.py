"""``python -m hmgen.bench --out out/bench [--quick]``: the benchmark run.

Writes ``bench.json`` (every number) and ``report.md`` (the readable report,
copied into BENCHMARKS.md) to the output folder.  ``--quick`` runs every
section with few repeats, a short closed-loop horizon and the cheap lambdify
variant only: it proves the benchmark works, its numbers mean little.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from . import baselines, closedloop, harness, mujoco_continuity, report

FULL = dict(n_states=1024, c_repeats=11, c_calls=200_000, py_repeats=7, py_calls=3000, slow_repeats=5,
            slow_calls=20, mj_repeats=21, mj_calls=20_000, pin_repeats=21, pin_calls=20_000, horizon=None,
            loop_repeats=5, mj_loop_repeats=3, batch_n=100_000, batch_repeats=11,
            lambdify=("two-stage", "model.lambdify"))
QUICK = dict(n_states=128, c_repeats=3, c_calls=5_000, py_repeats=3, py_calls=100, slow_repeats=3,
             slow_calls=3, mj_repeats=3, mj_calls=2_000, pin_repeats=3, pin_calls=2_000, horizon=0.2,
             loop_repeats=2, mj_loop_repeats=1, batch_n=10_000, batch_repeats=3, lambdify=("two-stage",))


def _mujoco_available() -> str | None:
    try:
        import mujoco  # noqa: F401
    except ImportError as e:  # the optional [bench] extra is not installed
        return f"mujoco is not importable ({e}); install the [bench] extra"
    return None


def run(out: Path, quick: bool, skip_mujoco: bool = False, log=print, skip_pinocchio: bool = False) -> dict:
    from hmgen.runtime import binding
    from hmgen.runtime.batch import Batch

    cfg = QUICK if quick else FULL
    t_start = time.perf_counter()
    res: dict = {"quick": quick, "config": {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
                 "machine": harness.machine(), "tools": harness.tool_versions(),
                 "python_clock": harness.PYTHON_CLOCK}
    # Load both libraries first: the batch library resolves libfivebar.so to
    # the copy already loaded, so both see the same build even if someone
    # rebuilds build/libfivebar.so during the run (recorded below).
    lib = binding.library()
    bt = Batch()
    lib_hash = harness.file_hash(lib.lib_path)
    st = harness.table1_states(lib, cfg["n_states"])
    res["states"] = {"n": st.n, "parameters": "params/table1.toml (Table 1)", "mode": 1}

    log("derivation cost ...")
    res["derivation"] = harness.derivation_cost(quick)
    res["op_count"] = {f["name"]: f["op_count"] for f in binding.load_meta()["functions"]}
    prefix = harness.cbuild.default_mechanism()
    res["body_ops"] = {f: harness.body_operation_counts(f"{prefix}_cg_{f}")
                       for f in ("inverse_dynamics", "forward_dynamics", "dependent_angles")}

    log("C harness ...")
    res["c"] = harness.run_c_harness(harness.BUILD / "bench_c", st, cfg["c_repeats"], cfg["c_calls"])
    res["c_raw"] = harness.run_c_harness(harness.BUILD / "bench_c_raw", st, cfg["c_repeats"], cfg["c_calls"])
    res["profile"] = None if quick else harness.callgrind_profile(st)

    log("baselines ...")
    from hmgen.derive.model import fivebar_model

    model = fivebar_model()
    b: dict = {}
    b["ctypes per call (runtime.binding)"] = baselines.time_binding(lib, st, cfg["py_repeats"], cfg["py_calls"])
    b["CasADi Function from Python"] = baselines.time_casadi(model, lib, st, cfg["py_repeats"], cfg["py_calls"] // 3)
    for variant in cfg["lambdify"]:
        for mod in ("math", "numpy"):
            log(f"  lambdify {variant} {mod} ...")
            calls = cfg["slow_calls"] if variant == "model.lambdify" else cfg["py_calls"] // 10
            b[f"SymPy lambdify ({mod}, {variant})"] = baselines.time_lambdify(model, lib, st, mod, variant,
                                                                              cfg["slow_repeats"], calls)
    b["numpy FD Christoffel reference"] = baselines.time_reference(lib, st, cfg["slow_repeats"],
                                                                   max(cfg["py_calls"] // 30, 3))
    skip = "skipped by --skip-mujoco" if skip_mujoco else _mujoco_available()
    res["mujoco_skipped"] = skip
    peers: dict = {}
    if not skip:
        log("MuJoCo ...")
        b["MuJoCo mj_inverse / mj_forward (Python loop)"] = baselines.time_mujoco(lib, st, cfg["py_repeats"],
                                                                                  cfg["py_calls"])
        mjp = {}
        for settings in ("defaults", "stiff"):
            for mode in ("cycle", "fixed"):
                log(f"  MuJoCo C harness, {settings} model, {mode} state ...")
                mjp[f"{settings}/{mode}"] = baselines.time_mujoco_c(lib, st, cfg["mj_repeats"], cfg["mj_calls"],
                                                                    settings, mode)
        mjp["instructions"] = None if quick else baselines.mujoco_instructions(st)
        peers["mujoco"] = mjp
        pins = mujoco_continuity.pins()
        if pins:
            log(f"  MuJoCo {pins[0]} for continuity (its own wheels, a child process) ...")
            res["mujoco_continuity"] = {pins[0]: mujoco_continuity.measure(pins, st.n, cfg["mj_repeats"],
                                                                           cfg["mj_calls"])}
    res["baselines"] = b
    from . import pinocchio_fivebar

    pin_skip = "skipped by --skip-pinocchio" if skip_pinocchio else pinocchio_fivebar.available()
    res["pinocchio_skipped"] = pin_skip
    if not pin_skip:
        log("Pinocchio (C++ harness; the first build takes minutes) ...")
        peers["pinocchio"] = pinocchio_fivebar.time_pinocchio_c(lib, st, cfg["pin_repeats"], cfg["pin_calls"])
    res["peers"] = peers

    log("closed loop ...")
    sc = closedloop.scenario(cfg["horizon"])
    ours = closedloop.run_ours(sc, cfg["loop_repeats"])
    cl = {"scenario": f"sim/scenarios/paper.toml, case {closedloop.CASE}", "horizon": sc.horizon, "dt": sc.dt,
          "steps": sc.nsteps, "ours": {k: v for k, v in ours.items() if k != "run"},
          "qdep_variants": closedloop.qdep_variants(sc, cfg["loop_repeats"]),
          "profile": None if quick else closedloop.instruction_profile()}
    if not skip:
        cl["mujoco"] = closedloop.run_mujoco(sc, lib, ours["run"], cfg["mj_loop_repeats"])
    res["closed_loop"] = cl

    log("batch API ...")
    idx = np.arange(cfg["batch_n"]) % st.n
    nq = lib.nq
    q, dq, ddq, tau = (np.ascontiguousarray(st.rows[idx, k * nq:(k + 1) * nq]) for k in range(4))
    ref = np.array([lib.inverse_dynamics(st.p, 1, q[i], dq[i], ddq[i]) for i in range(min(st.n, 64))])
    # The vectorised batch uses libmvec's sin/cos: equal to 1e-14, not bit for bit (verify/batch.py).
    if not np.all(np.abs(bt.inverse_dynamics(st.p, 1, q, dq, ddq)[:len(ref)] - ref)
                  <= 1e-14 * np.max(np.abs(ref), axis=1, keepdims=True)):
        raise AssertionError("batch inverse dynamics differs from the per-call library")
    walls_i, walls_f = [], []
    for _ in range(cfg["batch_repeats"]):
        t0 = time.thread_time_ns()
        bt.inverse_dynamics(st.p, 1, q, dq, ddq)
        walls_i.append((time.thread_time_ns() - t0) / cfg["batch_n"])
        t0 = time.thread_time_ns()
        bt.forward_dynamics(st.p, 1, q, dq, tau)
        walls_f.append((time.thread_time_ns() - t0) / cfg["batch_n"])
    res["batch"] = {"n": cfg["batch_n"], "inverse_dynamics": harness.stats(walls_i),
                    "forward_dynamics": harness.stats(walls_f)}

    try:  # bench/batch_scaling.py (another engineer's) fills the report's batch scaling section
        from . import batch_scaling
    except ImportError:
        batch_scaling = None
    if batch_scaling is not None and hasattr(batch_scaling, "measure"):
        log("batch scaling ...")
        res["batch_scaling"] = batch_scaling.measure(quick)

    res["library"] = {"path": str(lib.lib_path), "sha256_at_start": lib_hash,
                      "sha256_at_end": harness.file_hash(lib.lib_path)}
    res["floor"] = floor(res)
    res["ratios"] = ratios(res)
    res["targets"] = targets(res)
    res["elapsed_seconds"] = time.perf_counter() - t_start

    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(res, indent=2, sort_keys=True, default=_json) + "\n")
    (out / "report.md").write_text(report.render(res))
    log(f"wrote {out / 'bench.json'} and {out / 'report.md'} in {res['elapsed_seconds']:.1f} s")
    return res


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def unit_costs(c: dict) -> dict:
    """Throughput cost of one operation [ns] from the two sizes of its
    kernel: (t(2k) - t(k)) / k cancels the harness loop and its overlap with
    the operations.  mul_add_x32 -> x64 adds 32 multiplications and 32
    additions (64 operations); a division kernel's term has two additions
    besides its division, which are taken off."""
    unit = {op: max(c[big]["median"] - c[small]["median"], 0.0) / k
            for op, (small, big, k) in report.UNIT_KERNELS.items()}
    unit["div"] = max(unit["div"] - 2.0 * unit["addmul"], 0.0)
    return unit


def floor_of(ops: dict, unit: dict, measured: float, body: float | None = None) -> dict:
    """The operation-mix floor of one body: each operation at its throughput
    cost.  Ignores dependency chains (latency), loads and stores, so real
    straight-line code cannot beat it by much."""
    t_tr = sum(ops[k] * unit[k] for k in ("sin", "cos", "atan2", "sqrt"))
    n_addmul = ops["add_sub"] + ops["mul"] + ops["casadi_sq"]
    t_arith = ops["div"] * unit["div"] + n_addmul * unit["addmul"]
    fl = t_tr + t_arith
    out = {"unit_ns": unit, "transcendental_ns": t_tr, "arithmetic_ns": t_arith, "floor_ns": fl,
           "measured_ns": measured, "measured_over_floor": measured / fl if fl > 0 else float("inf"),
           "n_addmul": n_addmul, "n_div": ops["div"]}
    if body is not None:
        out.update(body_ns=body, body_over_floor=body / fl if fl > 0 else float("inf"))
    return out


def floor(res) -> dict:
    """Floor for fivebar_inverse_dynamics (and, under "forward", for forward
    dynamics) from the operation mix of its body."""
    c, unit = res["c"], unit_costs(res["c"])
    out = floor_of(res["body_ops"]["inverse_dynamics"], unit, c["fivebar_inverse_dynamics"]["median"],
                   res["c_raw"]["fivebar_cg_inverse_dynamics"]["median"])
    out["forward"] = floor_of(res["body_ops"]["forward_dynamics"], unit, c["fivebar_forward_dynamics"]["median"])
    return out


def _cpu_ghz() -> float:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("cpu MHz"):
                return float(line.split(":")[1]) / 1000.0
    except (OSError, ValueError):
        pass
    return 2.0


def ratios(res) -> dict:
    """their ns per call / our C ns per call, for each baseline and function."""
    ours = {"inverse_dynamics": res["c"]["fivebar_inverse_dynamics"]["median"],
            "forward_dynamics": res["c"]["fivebar_forward_dynamics"]["median"]}
    out = {}
    for name, row in res["baselines"].items():
        out[name] = {fn: row[fn]["median"] / ours[fn] for fn in ours if fn in row}
    return out


def peer_ratio(res, peer: str, key: str, fn: str):
    """Same-process ratio (their time / ours, median over interleaved
    repeats) of our validated-model call, or None if the peer did not run."""
    row = res.get("peers", {}).get(peer)
    if row is None:
        return None
    row = row[key] if key else row
    return row["same_process_ratios"][f"model_{fn}"]


def targets(res) -> list[dict]:
    c = res["c"]
    cl = res["closed_loop"]
    loop_10s = cl["ours"]["cpu_seconds"]["median"] * (10.0 / cl["horizon"])  # scaled to 10 s in quick mode
    rows = [
        ("inverse dynamics <= 100 ns/call", c["fivebar_inverse_dynamics"]["median"], 100.0, "ns", "<="),
        ("forward dynamics <= 150 ns/call", c["fivebar_forward_dynamics"]["median"], 150.0, "ns", "<="),
        ("10 s closed loop <= 50 ms (CPU time)", loop_10s * 1e3, 50.0, "ms", "<="),
        ("batch API <= 300 ns/state", res["batch"]["inverse_dynamics"]["median"], 300.0, "ns", "<="),
        ("inverse dynamics <= 1.3x its operation-mix floor", res["floor"]["measured_over_floor"], 1.3, "x", "<="),
        ("forward dynamics <= 1.3x its operation-mix floor", res["floor"]["forward"]["measured_over_floor"], 1.3,
         "x", "<="),
        ("make derive <= 10 s", res["derivation"]["total"], 10.0, "s", "<="),
    ]
    matched = cl["ours"].get("matched_model")
    if matched:
        rows.append(("10 s closed loop, exact model (fused control step) <= 50 ms (CPU time)",
                     matched["fused"]["median"] * (10.0 / cl["horizon"]) * 1e3, 50.0, "ms", "<="))
    bs = (res.get("batch_scaling") or {}).get("raw")
    if bs and 10_000 in bs["ns"]:
        rows.append(("batch inverse dynamics <= 15 ns/state at n = 1e4",
                     bs["median_ns_per_state"]["inverse_dynamics"][bs["ns"].index(10_000)], 15.0, "ns", "<="))
    for label, peer, key, fn, lim in (
            (">= 25x mj_inverse (MuJoCo defaults, latest)", "mujoco", "defaults/cycle", "inverse", 25.0),
            (">= 30x mj_forward (MuJoCo defaults, latest)", "mujoco", "defaults/cycle", "forward", 30.0),
            (">= 25x Pinocchio constraintDynamics", "pinocchio", None, "forward", 25.0)):
        r = peer_ratio(res, peer, key, fn)
        if r is not None:
            rows.append((label, r, lim, "x", ">="))
    out = [{"target": t, "value": v, "limit": lim, "unit": u,
            "met": bool(v <= lim) if op == "<=" else bool(v >= lim)} for t, v, lim, u, op in rows]
    for t in out:
        if not math.isfinite(t["value"]):
            t["met"] = False
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen bench", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("out/bench"))
    ap.add_argument("--quick", action="store_true", help="few repeats, short horizon: checks that it runs")
    ap.add_argument("--skip-mujoco", action="store_true", help="leave out the MuJoCo rows (with a reason)")
    ap.add_argument("--skip-pinocchio", action="store_true", help="leave out the Pinocchio rows (with a reason)")
    args = ap.parse_args(argv)
    run(args.out, args.quick, args.skip_mujoco, skip_pinocchio=args.skip_pinocchio)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
