"""Run every case of a scenario on the verified library and write the outputs.

Outputs in ``out_dir`` (each written atomically): metrics.json, metrics.csv,
trajectories.npz, report.md, fig*.png, and timing.json (wall times; the only
output that differs between two runs of the same scenario).
"""

from __future__ import annotations

import csv
import io
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import figures, report
from .binding import FiveBar
from .cloop import REPO, Loop, Run
from .errors import LibraryStatusError
from .metrics import case_metrics, rounded
from .output import atomic_path, write_json, write_text
from .scenario import Scenario, load_scenario
from .stamp import generated_hash, require_verified

DISCRETISATION = {
    "controller_sampled": "torque computed every dt from the sampled state and held constant over the period "
                          "(zero-order hold)",
    "controller_continuous": "torque re-evaluated at every RK4 stage (continuous-time law, for comparison)",
    "plant": "classical fixed-step RK4, substeps steps of dt/substeps per control period",
    "time": "t_k = k dt, k = 0..nsteps; metrics over every sample, tau[k] is the torque computed at t_k",
}


@dataclass
class Paths:
    lib: Path = REPO / "build" / "libfivebar.so"
    hmsim: Path = REPO / "build" / "libhmsim.so"
    generated: Path = REPO / "generated"
    stamp: Path = REPO / "build" / "verified.json"


@dataclass
class Result:
    scenario: Scenario
    runs: dict[str, Run]
    metrics: dict
    timing: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return all(r.complete for r in self.runs.values())


def simulate(scenario: Scenario, loop: Loop, log=print) -> tuple[dict[str, Run], dict[str, Run], dict]:
    runs, sweep, timing = {}, {}, {}
    for case in scenario.cases:
        r = loop.run_case(scenario, case, raise_on_fault=False)
        runs[case.name] = r
        timing[case.name] = r.wall_time
        state = "ok" if r.complete else f"INCOMPLETE: {r.fault}"
        log(f"  {case.name:<42s} {r.wall_time * 1e3:8.1f} ms  {state}")
    for case in scenario.phi_sweep:
        r = loop.run_case(scenario, case, raise_on_fault=False)
        sweep[case.name] = r
        timing[f"study.{case.name}"] = r.wall_time
    return runs, sweep, timing


def metrics_document(scenario: Scenario, runs: dict[str, Run], sweep: dict[str, Run], lib_hash: str) -> dict:
    doc = {
        "scenario": Path(scenario.source).name,
        "library_sha256": lib_hash,
        "plant": {"model_file": scenario.plant_path.name, "mode": scenario.mode},
        "discretisation": {
            **DISCRETISATION,
            "dt": scenario.dt,
            "substeps": scenario.substeps,
            "horizon": scenario.horizon,
            "nsteps": scenario.nsteps,
        },
        "units": {"error": "rad", "torque": "N m", "chattering": "N m per step", "dt": "s", "phi": "rad/s"},
        "complete": all(r.complete for r in runs.values()),
        "cases": {c.name: case_metrics(scenario, c, runs[c.name]) for c in scenario.cases},
    }
    if scenario.phi_sweep:
        doc["phi_sweep"] = [
            {"phi": c.gains["phi"], **{k: v for k, v in case_metrics(scenario, c, sweep[c.name]).items()
                                         if k in ("complete", "rms_error", "max_error", "rms_torque",
                                                  "max_torque", "chattering")}}
            for c in scenario.phi_sweep
        ]
    return rounded(doc)


def metrics_csv(doc: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ["rms_error", "max_error", "rms_torque", "max_torque", "chattering"]
    w.writerow(["case", "controller", "model", "control", "switching", "dt_s", "complete"]
               + [f"{c}_{j}" for c in cols for j in (1, 2)])
    for name, m in doc["cases"].items():
        w.writerow([name, m["controller"], m["model"], m["control"], m["switching"] or "", repr(m["dt"]),
                    str(m["complete"]).lower()] + [repr(x) for c in cols for x in (m[c] or ["", ""])])
    return buf.getvalue()


def write_npz(path: Path, scenario: Scenario, runs: dict[str, Run], q34_des: np.ndarray, t_des: np.ndarray):
    every = scenario.output_every
    arrays = {"dt": np.array(scenario.dt), "output_every": np.array(every),
              "desired.time": t_des, "desired.q34": q34_des}
    for name, r in runs.items():
        s = slice(None, None, every)
        arrays.update({
            f"{name}.time": r.t[s], f"{name}.q": r.q[s], f"{name}.dq": r.dq[s], f"{name}.q_des": r.q_des[s],
            f"{name}.tau": r.tau[s], f"{name}.q3": r.q34[s, 0], f"{name}.q4": r.q34[s, 1],
            f"{name}.complete": np.array(r.complete),
        })
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def desired_dependent(fb: FiveBar, scenario: Scenario, n: int = 2001, log=print):
    """``t``, ``q_des`` and ``(q_d3, q_d4)`` of the plant on the desired trajectory (``n`` points).

    If the desired path leaves the plant's workspace the arrays stop at the
    last point that assembles (and a line is logged), rather than hold NaN.
    """
    t = np.linspace(0.0, scenario.horizon, n)
    q_des, _, _ = scenario.trajectory.evaluate(t)
    q34 = []
    for k, q in enumerate(q_des):
        try:
            q34.append(fb.dependent_angles(scenario.p_plant, scenario.mode, q))
        except LibraryStatusError as exc:
            log(f"  desired trajectory does not assemble on the plant from t = {t[k]:.4g} s: {exc}")
            break
    k = len(q34)
    return t[:k], q_des[:k], np.array(q34).reshape(k, 2)


def model_error_bound(fb: FiveBar, scenario: Scenario, n: int = 2001) -> dict | None:
    """Left side of the paper's condition (31) on the desired path.

    On the sliding surface with e = 0 we have v = dq_des and dv = ddq_des, so
    the torque the estimated model gets wrong is
    ``inverse_dynamics(p_hat, q_d, dq_d, ddq_d) - inverse_dynamics(p, q_d, dq_d, ddq_d)``.
    Returns its per-joint maximum over ``n`` points for the first sliding-mode
    case's model, or None if the scenario has no such case.
    """
    smc = next((c for c in scenario.cases if c.controller == "sliding_mode"), None)
    if smc is None:
        return None
    t = np.linspace(0.0, scenario.horizon, n)
    q, dq, ddq = scenario.trajectory.evaluate(t)
    worst = np.zeros(2)
    try:
        for k in range(n):
            d = (fb.inverse_dynamics(smc.p_model, scenario.mode, q[k], dq[k], ddq[k])
                 - fb.inverse_dynamics(scenario.p_plant, scenario.mode, q[k], dq[k], ddq[k]))
            worst = np.maximum(worst, np.abs(d))
    except LibraryStatusError:
        return None
    return {"model": smc.model, "points": n, "max_model_error_torque": worst.tolist(),
            "Ks": list(smc.gains["Ks"]), "Ks_minus_max_model_error": (np.array(smc.gains["Ks"]) - worst).tolist()}


def make_figures(out: Path, scenario: Scenario, runs: dict[str, Run], t_des, q_des, q34_des):
    every = scenario.output_every
    figures.desired_joints(out / "fig3_desired_joints.png", t_des, q_des, q34_des)
    pick = lambda *names: [(n, runs[n]) for n in names if n in runs]  # noqa: E731
    figures.tracking_errors(out / "fig4_computed_torque.png", pick("ct_estimated", "ct_exact"),
                            "Computed torque: tracking errors (sampled, ZOH)", 1)
    figures.tracking_errors(out / "fig5_sliding_mode.png", pick("smc_estimated", "smc_estimated_boundary_layer"),
                            "Computed torque + sliding mode, estimated model: tracking errors", 1)
    z0 = min(1.0, scenario.horizon * 0.5)
    figures.torques(out / "fig_torques.png", pick("smc_estimated", "smc_estimated_boundary_layer", "ct_estimated"),
                    every, (z0, z0 + min(0.005, scenario.horizon * 0.1)))
    base = next((r for r in runs.values() if r.complete), next(iter(runs.values())))
    period = 2.0 * np.pi / abs(scenario.trajectory.rate[0]) if scenario.trajectory.rate[0] else scenario.horizon
    span = min(base.t[-1], period)
    figures.mechanism(out / "fig_mechanism.png", scenario.p_plant, base, np.linspace(0.0, span, 7)[:-1])


def run(scenario_path: str | Path, out_dir: str | Path, paths: Paths = Paths(), figs: bool = True,
        log=print, model_overrides: dict | None = None) -> Result:
    """Verify, simulate every case, write every output; return the :class:`Result`.

    Raises UnverifiedLibraryError before loading anything if the stamp does
    not match ``paths.generated``; InvalidScenarioError / InvalidParametersError
    for a bad scenario.  A faulting case does not raise: it is written
    marked incomplete (see ``Result.complete``).
    """
    require_verified(paths.generated, paths.stamp)
    scenario = load_scenario(scenario_path, model_overrides)
    fb = FiveBar(paths.lib, paths.generated / "fivebar_meta.json")
    loop = Loop(paths.hmsim, paths.generated)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log(f"{scenario.source}: {len(scenario.cases)} cases, {scenario.nsteps} steps of {scenario.dt:g} s")
    runs, sweep, timing = simulate(scenario, loop, log)
    doc = metrics_document(scenario, runs, sweep, generated_hash(paths.generated))
    bound = model_error_bound(fb, scenario)
    if bound is not None:
        doc["condition_31"] = rounded(bound)
    t_des, q_des, q34_des = desired_dependent(fb, scenario, log=log)
    write_npz(out / "trajectories.npz", scenario, runs, q34_des, t_des)
    write_json(out / "metrics.json", doc)
    write_text(out / "metrics.csv", metrics_csv(doc))
    write_text(out / "report.md", report.render(doc))
    if figs:
        make_figures(out, scenario, runs, t_des, q_des, q34_des)
    write_text(out / "timing.json", json.dumps({k: round(v, 6) for k, v in timing.items()}, indent=2) + "\n")
    return Result(scenario, runs, doc, timing)


def main_run(args) -> int:
    from .errors import InvalidParametersError, InvalidScenarioError, UnverifiedLibraryError

    paths = Paths(Path(args.lib), Path(args.hmsim), Path(args.generated), Path(args.stamp))
    t0 = time.perf_counter()
    overrides = {}
    for spec in args.params or []:
        key, sep, file = spec.partition("=")
        if not sep or not key or not file:
            print(f"error: --params expects KEY=FILE (a key of the scenario's [models]), got {spec!r}")
            return 2
        overrides[key] = file
    try:
        res = run(args.scenario, args.out, paths, figs=not args.no_figures, model_overrides=overrides)
    except UnverifiedLibraryError as exc:
        print(f"error: refusing to simulate on an unverified library: {exc}")
        return 2
    except (InvalidScenarioError, InvalidParametersError) as exc:
        print(f"error: {exc}")
        return 2
    except FileNotFoundError as exc:
        print(f"error: {exc}")
        return 2
    print(f"wrote {args.out} in {time.perf_counter() - t0:.2f} s")
    if not res.complete:
        bad = [n for n, r in res.runs.items() if not r.complete]
        print(f"error: incomplete case(s) {', '.join(bad)}: partial trajectories written, marked incomplete")
        return 3
    return 0
