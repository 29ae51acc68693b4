"""Run every case of a scenario on the verified library and write the outputs.

Outputs in ``out_dir``: metrics.json, metrics.csv, trajectories.npz,
report.md, fig*.png, optionally ``trajectories/<case>.csv``, and timing.json
(wall times; the only output that differs between two runs of the same
scenario).  ``measured_csv`` also writes one case's sensor signals (what
``python -m hmgen identify`` reads) to a file of its own.  The folder is written aside and renamed into place whole
(:class:`sim.output.StagedDir`), so a run that fails while writing leaves
``out_dir`` as it was.

In memory (a notebook): :func:`open_loop` then
``simulate(parse_scenario(...), loop)``; see sim/README.md.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import signal
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmgen.codegen import cbuild

from . import adaptive, figures, report
from hmgen.runtime.binding import Library
from .cloop import Loop, Run
from hmgen.runtime.errors import (InsufficientMemoryError, InvalidScenarioError, LibraryStatusError, OutputDirectoryError,
                     OutputWriteError)
from hmgen.sim.sensors import write_measured_csv
from .metrics import case_metrics, rounded
from .output import StagedDir, atomic_path, write_json, write_text
from .scenario import Scenario, load_scenario
from hmgen.runtime.stamp import generated_hash, require_verified

DISCRETISATION = {
    "controller_sampled": "torque computed every dt from the sampled state and held constant over the period "
                          "(zero-order hold)",
    "controller_continuous": "torque re-evaluated at every RK4 stage (continuous-time law, for comparison)",
    "plant": "classical fixed-step RK4, substeps steps of dt/substeps per control period",
    "time": "t_k = k dt, k = 0..nsteps; metrics over every sample, tau[k] is the torque computed at t_k",
}
#: Share of the available memory a run may plan to use; the rest is for
#: numpy's temporaries, matplotlib and everything else on the machine.
MEMORY_SHARE = 0.8


@dataclass
class Paths:
    """The built and verified pieces a run needs; None: the mechanism's own
    (``codegen.cbuild.paths(name)``).  ``Paths()`` are the default
    mechanism's."""

    lib: Path | None = None        # lib<p>.so
    hmsim: Path | None = None      # libhmsim_<p>.so, the C loop
    generated: Path | None = None  # the generated sources
    stamp: Path | None = None      # the gate's stamp for them

    def __post_init__(self):
        self._given = {k: getattr(self, k) is not None for k in ("lib", "hmsim", "generated", "stamp")}
        d = cbuild.paths()
        for k in ("lib", "hmsim", "generated", "stamp"):
            v = getattr(self, k)
            setattr(self, k, Path(v) if v is not None else getattr(d, k))

    def for_mechanism(self, name: str) -> "Paths":
        """These paths, with the ones not given explicitly taken from mechanism ``name``."""
        d = cbuild.paths(name)
        return Paths(*(getattr(self, k) if self._given[k] else getattr(d, k)
                       for k in ("lib", "hmsim", "generated", "stamp")))


@dataclass
class Result:
    scenario: Scenario
    runs: dict[str, Run]
    metrics: dict
    timing: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return all(r.complete for r in self.runs.values())


# ------------------------------------------------------------------ memory
def memory_needed(scenario: Scenario) -> int:
    """Bytes the trajectories of every case and sweep point take at once [B].

    The C loop fills preallocated float64 arrays with one row per sample:
    t, the state (2 nq), the desired q, dq, ddq (3 nq), the torque (nq) and
    the dependent angles (ndep) (see ``Loop.run_case``), and an adaptive
    case its estimate (ntheta); all runs stay in memory until the outputs
    are written.  Metrics add about 4 nq columns of temporaries for one run
    at a time.
    """
    rows = scenario.nsteps + 1
    per_row = 8 * (1 + 6 * scenario.nq + scenario.ndep)
    nruns = len(scenario.cases) + len(scenario.phi_sweep)
    estimates = sum(len(c.gains["Gamma"]) for c in scenario.cases if c.controller == "adaptive")
    return rows * (per_row * nruns + 8 * estimates + 8 * 4 * scenario.nq)


def available_memory() -> int | None:
    """Bytes the kernel reports as available (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000


#: A lower bound on the wall time of one RK4 step of the C loop [s]: the
#: fastest mechanism (the slider-crank) takes about 0.35 us a substep on one core.
SECONDS_PER_STEP = 0.2e-6
#: A run planned (at that lower bound) to take longer than this is refused.
MAX_RUN_SECONDS = 3600.0


def time_needed(scenario: Scenario) -> float:
    """A lower bound on the wall time [s] of simulating every case and sweep point."""
    nruns = len(scenario.cases) + len(scenario.phi_sweep)
    return float(scenario.nsteps) * float(scenario.substeps) * nruns * SECONDS_PER_STEP


def _duration(s: float) -> str:
    for unit, n in (("s", 60), ("min", 60), ("h", 24)):
        if s < n:
            return f"{s:.3g} {unit}"
        s /= n
    return f"{s:.3g} days"


def check_memory(scenario: Scenario, available: int | None = None) -> int:
    """Refuse a scenario whose trajectories would not fit, or that would run
    for more than :data:`MAX_RUN_SECONDS`; return the bytes needed.

    Raises
    ------
    InsufficientMemoryError
        Naming ``simulation.horizon``, the size needed and the size available;
        or ``simulation.substeps``, the steps and the time they would take.
    """
    need = memory_needed(scenario)
    have = available_memory() if available is None else available
    if have is not None and need > MEMORY_SHARE * have:
        nruns = len(scenario.cases) + len(scenario.phi_sweep)
        raise InsufficientMemoryError(
            f"simulation.horizon: {scenario.horizon:g} s at dt = {scenario.dt:g} s is {scenario.nsteps + 1:.4g} "
            f"samples per run; keeping every sample of {nruns} run(s) needs about {_size(need)} of memory and "
            f"{_size(have)} is available. Shorten simulation.horizon or raise simulation.dt (or run fewer "
            f"cases); simulation.output_every (now {scenario.output_every}) thins only the saved files, "
            "because the metrics use every sample")
    secs = time_needed(scenario)
    if secs > MAX_RUN_SECONDS:
        nruns = len(scenario.cases) + len(scenario.phi_sweep)
        key = "simulation.substeps" if scenario.substeps > 1 else "simulation.horizon"
        raise InsufficientMemoryError(
            f"{key}: {scenario.substeps:g} RK4 step(s) per period x {scenario.nsteps:g} periods x "
            f"{nruns} run(s) is {float(scenario.substeps) * scenario.nsteps * nruns:.3g} plant steps: at least "
            f"{_duration(secs)} (at {SECONDS_PER_STEP * 1e6:g} us a step; refused beyond "
            f"{_duration(MAX_RUN_SECONDS)}), with {_size(need)} of memory. Lower simulation.substeps or "
            "simulation.horizon, or raise simulation.dt")
    return need


# ------------------------------------------------------------------ simulate
def open_loop(paths: Paths | None = None, mechanism: str | None = None) -> Loop:
    """The verified C loop for :func:`simulate` (refuses an unverified library)."""
    paths = (paths or Paths()).for_mechanism(mechanism or cbuild.default_mechanism())
    require_verified(paths.generated, paths.stamp)
    return Loop(paths.hmsim, paths.generated)


def simulate(scenario: Scenario, loop: Loop, log=print) -> tuple[dict[str, Run], dict[str, Run], dict]:
    """Run every case and sweep point; return ``(runs, sweep, timing)``.

    ``runs`` and ``sweep`` map case names to :class:`sim.cloop.Run`,
    ``timing`` names to wall times [s].  A faulting case does not raise: its
    run is partial with ``complete = False``.  Raises InsufficientMemoryError
    before allocating if the trajectories would not fit.
    """
    check_memory(scenario)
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


# ------------------------------------------------------------------ metrics
def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def metrics_document(scenario: Scenario, runs: dict[str, Run], sweep: dict[str, Run], lib_hash: str) -> dict:
    doc = {
        "scenario": Path(scenario.source).name,
        "library_sha256": lib_hash,
        "plant": {"model_file": scenario.plant_path.name, "mode": scenario.mode,
                  # only where the mode is not a plain sign, so single-dyad documents keep their keys
                  **({"mode_encoding": scenario.mode_encoding} if scenario.mode_encoding != "sign" else {})},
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
        "mechanism": {"name": scenario.mechanism, "nq": scenario.nq, "q": list(scenario.q_names),
                      "q_dep": list(scenario.q_dep_names)},
        "parameter_files": {k: {"path": str(m.path), "given": m.given, "sha256": m.sha256,
                                "replaced_on_command_line": m.overridden}
                            for k, m in scenario.models.items()},
        "report": {"paper": scenario.reproduces_paper, "models": dict(scenario.model_notes),
                   "eta": None if scenario.eta is None else list(scenario.eta)},
    }
    src = Path(scenario.source)
    if src.is_file():
        doc["scenario_file"] = {"path": str(src.resolve()), "sha256": _sha256(src)}
    for c in scenario.cases:
        doc["cases"][c.name]["label"] = c.label
        run = runs[c.name]
        if not run.complete:
            doc["cases"][c.name]["stopped_at"] = float(run.t[-1]) if len(run.t) else 0.0
    if scenario.phi_sweep:
        doc["study"] = {"model": scenario.phi_sweep[0].model, "model_file": scenario.phi_sweep[0].model_path.name}
        doc["phi_sweep"] = [
            {"phi": c.gains["phi"], **{k: v for k, v in case_metrics(scenario, c, sweep[c.name]).items()
                                         if k in ("complete", "rms_error", "max_error", "rms_torque",
                                                  "max_torque", "chattering")}}
            for c in scenario.phi_sweep
        ]
    return finite_or_none(rounded(doc))


def finite_or_none(obj):
    """Copy of ``obj`` with every non-finite float replaced by None (JSON null).

    A run that diverged before its fault (an adaptive estimate drifting near
    a singularity) can square its torques past the largest double; its
    statistics are then written as null rather than refused by the JSON
    writer.
    """
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    return obj


def metrics_csv(doc: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = ["rms_error", "max_error", "rms_torque", "max_torque", "chattering"]
    nq = doc["mechanism"]["nq"]
    w.writerow(["case", "label", "controller", "model", "control", "switching", "dt_s", "complete"]
               + [f"{c}_{j}" for c in cols for j in range(1, nq + 1)])
    for name, m in doc["cases"].items():
        w.writerow([name, m["label"], m["controller"], m["model"], m["control"], m["switching"] or "",
                    repr(m["dt"]), str(m["complete"]).lower()]
                   + ["" if x is None else repr(x) for c in cols for x in (m[c] or [""] * nq)])
    return buf.getvalue()


def add_adaptive(doc: dict, fb: Library, scenario: Scenario, runs: dict[str, Run]) -> None:
    """Each adaptive case's estimate against the plant's base parameters and the path's excitation,
    under ``cases.<name>.adaptive`` (rounded like the rest)."""
    cases = [c for c in scenario.cases if c.controller == "adaptive"]
    if not cases:
        return
    truth = fb.base_parameters(scenario.p_plant)
    for c in cases:
        rec = adaptive.estimate_metrics(scenario, c, runs[c.name], truth, fb.theta_names)
        try:
            rec["excitation"] = adaptive.excitation(fb, scenario, c)
        except LibraryStatusError as exc:
            rec["excitation"] = {"error": str(exc)}
        doc["cases"][c.name]["adaptive"] = finite_or_none(rounded(rec))


def model_error_bound(fb: Library, scenario: Scenario, n: int = 2001) -> dict | None:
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
    worst = np.zeros(scenario.nq)
    try:
        for k in range(n):
            d = (fb.inverse_dynamics(smc.p_model, scenario.mode, q[k], dq[k], ddq[k])
                 - fb.inverse_dynamics(scenario.p_plant, scenario.mode, q[k], dq[k], ddq[k]))
            worst = np.maximum(worst, np.abs(d))
    except LibraryStatusError:
        return None
    out = {"model": smc.model, "case": smc.name, "points": n, "max_model_error_torque": worst.tolist(),
           "Ks": list(smc.gains["Ks"]), "Ks_minus_max_model_error": (np.array(smc.gains["Ks"]) - worst).tolist()}
    if scenario.eta is not None:
        out["eta"] = list(scenario.eta)
    return out


# ------------------------------------------------------------------ trajectories
def dependent(run: Run) -> np.ndarray:
    """The plant's dependent coordinates of ``run``, shape (n, ndep)."""
    return run.qdep


@dataclass
class DesiredPath:
    """The plant on the desired trajectory: ``t`` (k,), ``q`` (k, nq), ``q_dep`` (k, ndep).

    ``stops_at``/``reason`` are set when the path leaves the plant's
    workspace: the arrays then end at the last point that assembles.
    """

    t: np.ndarray
    q: np.ndarray
    q_dep: np.ndarray
    stops_at: float | None = None
    reason: str = ""


def desired_path(fb: Library, scenario: Scenario, n: int = 2001) -> DesiredPath:
    """Solve the plant's loop closure along the desired trajectory (``n`` points)."""
    t = np.linspace(0.0, scenario.horizon, n)
    q_des, _, _ = scenario.trajectory.evaluate(t)
    dep = []
    for k, q in enumerate(q_des):
        try:
            dep.append(fb.dependent_angles(scenario.p_plant, scenario.mode, q))
        except LibraryStatusError as exc:
            return DesiredPath(t[:k], q_des[:k], np.array(dep).reshape(k, scenario.ndep), float(t[k]), str(exc))
    return DesiredPath(t, q_des, np.array(dep).reshape(n, scenario.ndep))


def boundary_layer_ratios(fb: Library, scenario: Scenario, desired: DesiredPath,
                          points: int = 201) -> dict[str, np.ndarray]:
    """``dt Ks_i max (D^-1)_ii / phi`` per coordinate, for each sampled sat(s/phi) case.

    Inside the boundary layer the law is a gain Ks/phi on s, and the plant
    turns it into ds/dt = -D^-1 Ks s / phi; held over a sample period dt, the
    discrete loop s_{k+1} = (1 - dt Ks_i (D^-1)_ii / phi) s_k is stable only
    while that number stays below 2 (generated/<p>/<p>.h, the sliding-mode
    comment).  (D^-1)_ii is the plant's, from the library, at the case's
    initial state and at up to ``points`` points of the desired path, its
    maximum taken.  Returns {case name: ratios (nq,)}; continuous cases (the
    law re-evaluated at every RK4 stage) and the [study] phi sweep (which
    crosses the limit on purpose) are not checked.
    """
    cases = [c for c in scenario.cases
             if c.controller == "sliding_mode" and c.boundary_layer and c.control == "sampled"]
    if not cases:
        return {}
    q0 = scenario.initial_state()[: scenario.nq]
    qs = [q0]
    if len(desired.q):
        qs += list(desired.q[np.unique(np.linspace(0, len(desired.q) - 1, points).astype(int))])
    dinv = None
    for q in qs:
        try:
            d = np.diag(np.linalg.inv(fb.mass_matrix(scenario.p_plant, scenario.mode, q)))
        except (LibraryStatusError, np.linalg.LinAlgError):
            continue  # the fault, if the run meets it, is reported as the case's
        dinv = d if dinv is None else np.maximum(dinv, d)
    if dinv is None:
        return {}
    return {c.name: scenario.dt * np.asarray(c.gains["Ks"], float) * dinv / float(c.gains["phi"]) for c in cases}


def boundary_layer_warnings(fb: Library, scenario: Scenario, desired: DesiredPath) -> list[str]:
    """One line per sampled sat(s/phi) case whose boundary layer is unstable at dt."""
    out = []
    for name, r in boundary_layer_ratios(fb, scenario, desired).items():
        bad = [i for i, x in enumerate(r) if not x < 2.0]
        if not bad:
            continue
        c = scenario.case(name)
        worst = max(bad, key=lambda i: r[i])
        need = float(c.gains["phi"]) * r[worst] / 2.0
        what = ", ".join(f"{scenario.q_names[i]} {r[i]:.3g}" for i in bad)
        out.append(f"case {name}: at dt = {scenario.dt:g} s its boundary layer phi = {float(c.gains['phi']):g} "
                   f"rad/s is unstable when sampled (dt Ks_i max (D^-1)_ii / phi = {what}, must be < 2); "
                   f"it will chatter like sgn(s) unless phi > {need:.3g} rad/s or dt is shorter")
    return out


def write_npz(path: Path, scenario: Scenario, runs: dict[str, Run], desired: DesiredPath):
    every = scenario.output_every
    arrays = {"dt": np.array(scenario.dt), "output_every": np.array(every),
              "desired.time": desired.t, "desired.q_dep": desired.q_dep}
    for name, r in runs.items():
        s = slice(None, None, every)
        arrays.update({
            f"{name}.time": r.t[s], f"{name}.q": r.q[s], f"{name}.dq": r.dq[s], f"{name}.q_des": r.q_des[s],
            f"{name}.tau": r.tau[s], f"{name}.complete": np.array(r.complete),
        })
        if r.theta_hat is not None:
            arrays[f"{name}.theta_hat"] = r.theta_hat[s]
        for j, qn in enumerate(scenario.q_dep_names):
            arrays[f"{name}.{qn}"] = dependent(r)[s, j]
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def trajectory_csv(scenario: Scenario, run: Run) -> str:
    """One case's trajectory as CSV, every ``output_every``-th sample.

    Columns: t [s], each q [rad], dq [rad/s], q_des [rad], tau [N m] per
    independent coordinate, then each dependent angle [rad].
    """
    qn, dn = scenario.q_names, scenario.q_dep_names
    head = (["t"] + list(qn) + [f"d{q}" for q in qn] + [f"{q}_des" for q in qn]
            + [f"tau_{q}" for q in qn] + list(dn))
    s = slice(None, None, scenario.output_every)
    cols = np.column_stack([run.t[s], run.q[s], run.dq[s], run.q_des[s], run.tau[s], dependent(run)[s, :len(dn)]])
    buf = io.StringIO()
    buf.write(",".join(head) + "\n")
    np.savetxt(buf, cols, delimiter=",", fmt="%.17g")
    return buf.getvalue()


def coordinate_kinds(meta: dict | None, scenario: Scenario) -> list[str]:
    """The kind ("angle", "displacement") of each independent coordinate, from the meta's
    ``coordinates`` records (angles where a meta has none)."""
    kinds = {c["name"]: c.get("kind", "angle") for c in (meta or {}).get("coordinates", [])}
    return [kinds.get(n, "angle") for n in scenario.q_names]


def make_figures(out: Path, scenario: Scenario, runs: dict[str, Run], desired: DesiredPath, meta: dict | None,
                 fb=None, doc: dict | None = None):
    figures.desired_joints(out / "fig3_desired_joints.png", desired, scenario)
    for controller, fname in figures.ERROR_FIGURES.items():
        group = [(c, runs[c.name]) for c in scenario.cases if c.controller == controller]
        if group:
            figures.tracking_errors(out / fname, figures.grouped(group), controller, coordinate_kinds(meta, scenario))
    figures.torques(out / "fig_torques.png", figures.grouped([(c, runs[c.name]) for c in scenario.cases]))
    base = next((r for r in runs.values() if r.complete), next(iter(runs.values())))
    rate = scenario.trajectory.rate[0]
    period = 2.0 * np.pi / abs(rate) if rate else scenario.horizon
    span = min(base.t[-1], period) if len(base.t) else 0.0
    figures.mechanism(out / "fig_mechanism.png", scenario, base, np.linspace(0.0, span, 7)[:-1], meta)
    if fb is not None and meta and meta.get("output"):
        output_figure(out / "fig_output.png", fb, scenario, runs, desired, meta["output"]["point"])
    ad = [(c, runs[c.name]) for c in scenario.cases
          if c.controller == "adaptive" and runs[c.name].theta_hat is not None]
    if ad and fb is not None:
        figures.theta_hat(out / figures.THETA_FIGURE, ad, fb.base_parameters(scenario.p_plant), fb.theta_names)


def _output_samples(fb, scenario: Scenario, t, q, dq, n_max: int = 2000):
    """Output point position and velocity at up to ``n_max`` of the samples."""
    idx = np.unique(np.linspace(0, len(t) - 1, min(len(t), n_max)).astype(int)) if len(t) else np.arange(0)
    zero = np.zeros(scenario.nq)
    x, v = np.empty((len(idx), 2)), np.empty((len(idx), 2))
    for i, k in enumerate(idx):
        xk, vk, _, _ = fb.output_kinematics(scenario.p_plant, scenario.mode, q[k], dq[k], zero)
        x[i], v[i] = xk, vk
    return t[idx], x, v


def load_windows(scenario: Scenario) -> list[tuple[float, float]]:
    """The time intervals in which [load] acts, within the horizon."""
    ld = scenario.load
    if ld is None:
        return []
    if ld.period <= 0:
        return [(ld.start, min(ld.stop, scenario.horizon))] if ld.start < scenario.horizon else []
    out, k = [], 0
    while k * ld.period + ld.start < scenario.horizon:
        out.append((k * ld.period + ld.start, min(k * ld.period + ld.stop, scenario.horizon)))
        k += 1
    return out


def output_figure(path: Path, fb, scenario: Scenario, runs: dict[str, Run], desired: DesiredPath, point: str):
    traces = []
    for c in scenario.cases:
        r = runs[c.name]
        tt, x, v = _output_samples(fb, scenario, r.t, r.q, r.dq)
        traces.append((c, tt, x, v))
    q_des, dq_des, _ = scenario.trajectory.evaluate(desired.t)
    td, xd, _ = _output_samples(fb, scenario, desired.t, q_des[: len(desired.t)], dq_des[: len(desired.t)])
    figures.output_motion(path, point, traces, (td, xd), load_windows(scenario))


# ------------------------------------------------------------------ run
def measured_case(scenario: Scenario, name: str | None) -> str:
    """The case whose sensor signals ``--measured-csv`` writes: ``name``, or the only case.

    Raises InvalidScenarioError naming ``--measured-case`` for an unknown
    name, or when the scenario has several cases and none is named.
    """
    names = [c.name for c in scenario.cases]
    if name is None:
        if len(names) == 1:
            return names[0]
        raise InvalidScenarioError(f"--measured-csv: the scenario has {len(names)} cases; name one with "
                                   f"--measured-case ({', '.join(names)})")
    if name not in names:
        raise InvalidScenarioError(f"--measured-case: unknown case {name!r} (the scenario's cases: "
                                   f"{', '.join(names)})")
    return name


def write_measured(path: str | Path, scenario: Scenario, run_: Run) -> Path:
    """Write the sensors' view of ``run_`` (``[sensors]``: quantisation, noise, delay) as the identify CSV."""
    path = Path(path)
    with atomic_path(path) as tmp:
        write_measured_csv(run_, scenario, tmp)
    return path


def check_output_file(path: str | Path, option: str) -> None:
    """Refuse, before any work, an output file that cannot be written: a
    folder, a path whose parent is missing or not a folder, or one in a
    folder that cannot be written (OutputDirectoryError naming ``option``)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputDirectoryError(f"{option} {path}: is a folder; give a file name (e.g. {path / 'measured.csv'})")
    if path.exists() and not path.is_file():
        raise OutputDirectoryError(f"{option} {path}: exists and is not a regular file")
    if not parent.is_dir():
        why = "does not exist" if not parent.exists() else "is not a folder"
        raise OutputDirectoryError(f"{option} {path}: its folder {parent} {why}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputDirectoryError(f"{option} {path}: its folder {parent} cannot be written")


def run(scenario_path: str | Path, out_dir: str | Path, paths: Paths | None = None, figs: bool = True,
        log=print, model_overrides: dict | None = None, force: bool = False, csv_out: bool = False,
        warn=None, measured_csv: str | Path | None = None, measured_case_name: str | None = None) -> Result:
    """Verify, check, simulate every case, write every output; return the :class:`Result`.

    Everything that can be refused is refused before the first case runs:
    UnverifiedLibraryError if the stamp does not match ``paths.generated``;
    InvalidScenarioError / InvalidParametersError for a bad scenario;
    InsufficientMemoryError if the trajectories would not fit;
    OutputDirectoryError if ``out_dir`` cannot take the run.  A failure while
    writing raises OutputWriteError and leaves ``out_dir`` as it was.  A
    faulting case does not raise: it is written marked incomplete (see
    ``Result.complete``).  ``warn(text)`` reports a problem found before the
    run (default: ``log``).  ``measured_csv``: also write the sensor signals
    of case ``measured_case_name`` (default: the only case; an unknown name
    is refused before the run) to that file, after the outputs.
    """
    warn = warn or log
    if measured_case_name is not None and measured_csv is None:
        raise InvalidScenarioError("--measured-case: only with --measured-csv FILE")
    scenario = load_scenario(scenario_path, model_overrides)
    which = measured_case(scenario, measured_case_name) if measured_csv is not None else None
    if measured_csv is not None:
        check_output_file(measured_csv, "--measured-csv")
    paths = (paths or Paths()).for_mechanism(scenario.mechanism)
    require_verified(paths.generated, paths.stamp)
    check_memory(scenario)
    stage = StagedDir(out_dir, force)
    tmp = stage.check()
    try:
        fb = Library(paths.lib, paths.generated / f"{scenario.mechanism}_meta.json")
        loop = Loop(paths.hmsim, paths.generated)
        desired = desired_path(fb, scenario)
        if desired.stops_at is not None:
            warn(f"the desired trajectory leaves the plant's workspace at t = {desired.stops_at:.4g} s "
                 f"({desired.reason}); every case will stop near there")
        for text in boundary_layer_warnings(fb, scenario, desired):
            warn(text)
        log(f"{scenario.source}: {len(scenario.cases)} cases, {scenario.nsteps} steps of {scenario.dt:g} s")
        runs, sweep, timing = simulate(scenario, loop, log)
        doc = metrics_document(scenario, runs, sweep, generated_hash(paths.generated))
        kinds = coordinate_kinds(getattr(fb, "meta", None), scenario)
        if any(k != "angle" for k in kinds):  # an all-angle document keeps its keys (errors in mrad)
            doc["mechanism"]["q_kinds"] = kinds
        bound = model_error_bound(fb, scenario)
        if bound is not None:
            doc["condition_31"] = rounded(bound)
        add_adaptive(doc, fb, scenario, runs)
    except BaseException:
        stage.abort()
        raise
    try:
        write_npz(tmp / "trajectories.npz", scenario, runs, desired)
        if csv_out:
            (tmp / "trajectories").mkdir()
            for name, r in runs.items():
                write_text(tmp / "trajectories" / f"{name}.csv", trajectory_csv(scenario, r))
        write_json(tmp / "metrics.json", doc)
        write_text(tmp / "metrics.csv", metrics_csv(doc))
        write_text(tmp / "report.md", report.render(doc))
        if figs:
            make_figures(tmp, scenario, runs, desired, getattr(fb, "meta", None), fb, doc)
        write_text(tmp / "timing.json", json.dumps({k: round(v, 6) for k, v in timing.items()}, indent=2) + "\n")
        stage.commit()
    except OSError as exc:
        stage.abort()
        if isinstance(exc, OutputDirectoryError):
            raise
        what = Path(exc.filename).name if getattr(exc, "filename", None) else "an output"
        raise OutputWriteError(f"--out {out_dir}: writing {what} failed: {exc.strerror or exc}; "
                               f"nothing was written, {out_dir} keeps what it held") from None
    except BaseException:
        stage.abort()
        raise
    if which is not None:
        try:
            write_measured(measured_csv, scenario, runs[which])
        except OSError as exc:
            raise OutputWriteError(f"--measured-csv {measured_csv}: writing failed: {exc.strerror or exc} "
                                   f"(--out {out_dir} was written)") from None
    return Result(scenario, runs, doc, timing)


def _error(text: str) -> None:
    print(f"error: {text}", file=sys.stderr)


def _warning_line(message, category, filename, lineno, file=None, line=None):
    # One line per warning: the message already names the file; Python's
    # default would echo a source line under it.
    print(f"warning: {message}", file=sys.stderr)


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the staged output is removed
    on the way out (the default action would kill the process and leave the
    ``.OUT.partial-*`` folder behind)."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main_run(args) -> int:
    """``hmgen sim run``; Ctrl-C exits 130 and SIGTERM 143, one line each, with
    --out as it was (the staged run is dropped)."""
    on_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if on_main else None
    try:
        return _main_run(args)
    except KeyboardInterrupt:
        _error(f"interrupted (SIGINT): nothing written, --out {args.out} keeps what it held")
        return 130
    except Terminated:
        _error(f"terminated (SIGTERM): nothing written, --out {args.out} keeps what it held")
        return 128 + signal.SIGTERM
    finally:
        if on_main:
            signal.signal(signal.SIGTERM, previous)


def _main_run(args) -> int:
    from hmgen.runtime.errors import InvalidParametersError, InvalidScenarioError, UnverifiedLibraryError

    paths = Paths(args.lib, args.hmsim, args.generated, args.stamp)
    t0 = time.perf_counter()
    overrides = {}
    for spec in args.params or []:
        key, sep, file = spec.partition("=")
        if not sep or not key or not file:
            _error(f"--params expects KEY=FILE (a key of the scenario's [models]), got {spec!r}")
            return 2
        from hmgen.runtime.packaged import resolve

        overrides[key] = str(resolve(file, "params"))
    with warnings.catch_warnings():
        warnings.showwarning = _warning_line
        try:
            res = run(args.scenario, args.out, paths, figs=not args.no_figures, model_overrides=overrides,
                      force=getattr(args, "force", False), csv_out=getattr(args, "csv", False),
                      warn=lambda text: print(f"warning: {text}", file=sys.stderr),
                      measured_csv=getattr(args, "measured_csv", None),
                      measured_case_name=getattr(args, "measured_case", None))
        except UnverifiedLibraryError as exc:
            _error(f"refusing to simulate on an unverified library: {exc}")
            return 2
        except OutputWriteError as exc:
            _error(str(exc))
            return 4
        except (InvalidScenarioError, InvalidParametersError, InsufficientMemoryError, OutputDirectoryError) as exc:
            _error(str(exc))
            return 2
        except FileNotFoundError as exc:
            _error(str(exc))
            return 2
    print(f"wrote {args.out} in {time.perf_counter() - t0:.2f} s")
    if not res.complete:
        bad = [n for n, r in res.runs.items() if not r.complete]
        _error(f"incomplete case(s) {', '.join(bad)}: partial trajectories written, marked incomplete")
        return 3
    return 0
