"""Sweep files: a base scenario and the runs to make of it, validated once.

A sweep file (TOML; ``studies/sweeps/robustness.toml`` is a commented example):

``scenario``        the base scenario, relative to the sweep file's folder;
``cases``           optional: names of the base scenario's cases to run
                    (default: all of them);
``seed``            integer; required with ``[uncertainty]``;
``[labels]``        optional: case name -> label for the table and figures
                    (default: the case's own label);
``[simulation]``    optional: ``horizon`` [s] and ``dt`` [s] replacing the
                    base scenario's (a shorter horizon for a quick study);
``[grid]``          optional: lists of values whose Cartesian product is run
                    for every case; keys ``dt`` [s] (sample time),
                    ``controller`` (recast a case: its gains then come from
                    the base scenario's ``[controller.<name>]`` table),
                    ``phi`` [rad/s] (boundary layer; 0 = sgn(s); sliding-mode
                    cases only), ``Kp`` [1/s^2], ``Kv`` [1/s] (computed-torque
                    cases only), ``P`` [1/s], ``Ks`` [N m] (sliding-mode cases
                    only), each gain value a per-joint list;
``[uncertainty]``   optional: Monte Carlo over the controllers' estimate:
                    ``levels`` (relative, e.g. 0.1 = 10 %), ``draws`` per
                    level, ``distribution`` (``uniform``: each parameter
                    times 1 + level u, u in [-1, 1]; ``normal``: 1 + level z,
                    z standard normal), ``parameters`` (names from the
                    mechanism's meta; default: every one whose role is not
                    ``gravity``).  The estimate is drawn around the *plant's*
                    parameters, whatever model the case names.

Draw ``k`` uses the random numbers of ``numpy.random.default_rng([seed, k])``
alone, so a run's estimate depends on (seed, draw), never on which worker
ran it or in what order; the same draw is shared by every case, grid point
and level (common random numbers: the controllers meet the same estimates,
and a level scales the same direction).  A level of 0 has one draw: every
draw would be the plant itself.

Every rule broken raises :class:`InvalidSweepError` naming the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmgen.runtime.errors import HmgenError
from hmgen.sim.scenario import GAIN_KEYS, Scenario, load_scenario, mechanism_meta

import hmgen

DISTRIBUTIONS = ("uniform", "normal")
GRID_KEYS = ("dt", "controller", "phi", "Kp", "Kv", "P", "Ks")
#: Which controller a grid key applies to (None: every case).
GRID_APPLIES = {"dt": None, "controller": None, "phi": "sliding_mode", "Kp": "computed_torque",
                "Kv": "computed_torque", "P": "sliding_mode", "Ks": "sliding_mode"}


class InvalidSweepError(HmgenError, ValueError):
    """A sweep file breaks a rule; the message names the key."""


def _err(key: str, rule: str):
    raise InvalidSweepError(f"{key}: {rule}")


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: everything a worker needs besides the base scenario.

    ``p_model`` is the controllers' parameter vector (the case's own model
    when there is no uncertainty); ``gains`` the case's gains with the grid
    applied; ``level``/``draw`` are None without ``[uncertainty]``.
    """

    index: int
    case: str
    label: str
    controller: str
    control: str
    boundary_layer: bool
    gains: dict
    dt: float
    horizon: float
    level: float | None
    draw: int | None
    p_model: tuple[float, ...]


@dataclass(frozen=True)
class Sweep:
    source: Path
    scenario_path: Path
    seed: int | None
    distribution: str | None
    parameters: tuple[str, ...]        # names of the perturbed parameters
    param_names: tuple[str, ...]       # every parameter, in the library's order
    nq: int
    runs: tuple[RunSpec, ...]

    def identity(self) -> str:
        """Hash of every run's inputs: two sweeps with the same runs share a table."""
        doc = [run_inputs(r, self) for r in self.runs]
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def run_inputs(r: RunSpec, sweep: Sweep) -> dict:
    """The input columns of one run's row (plain str / int / float / None)."""
    nq = sweep.nq
    row = {"run": r.index, "case": r.case, "label": r.label, "controller": r.controller, "control": r.control,
           "switching": ("sat(s/phi)" if r.boundary_layer else "sgn(s)") if r.controller == "sliding_mode" else "",
           "dt": r.dt, "horizon": r.horizon, "level": r.level, "draw": r.draw,
           "distribution": sweep.distribution if r.level is not None else None}
    for keys in GAIN_KEYS.values():
        for k in keys:
            if k == "phi":
                row["phi"] = r.gains.get("phi")
                continue
            v = r.gains.get(k)
            for j in range(nq):
                row[f"{k}_{j + 1}"] = None if v is None else float(v[j])
    for name, x in zip(sweep.param_names, r.p_model):
        row[f"model_{name}"] = x
    return row


# ------------------------------------------------------------------ checks
def _number(v, key: str, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        _err(key, f"must be a finite number, got {v!r}")
    if positive and not v > 0:
        _err(key, f"must be > 0, got {v!r}")
    if nonneg and v < 0:
        _err(key, f"must be >= 0, got {v!r}")
    return float(v)


def _list(tab: dict, k: str, key: str) -> list:
    v = tab[k]
    if not isinstance(v, list) or not v:
        _err(key, f"must be a non-empty array, got {v!r}")
    return v


def _gain_vector(v, key: str, nq: int) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != nq:
        _err(key, f"must be a list of {nq} gains (one per joint), got {v!r}")
    return tuple(_number(x, f"{key}[{j}]", nonneg=True) for j, x in enumerate(v))


def _steps(horizon: float, dt: float, key: str) -> int:
    if not horizon / dt < 2.0**62:  # also an overflow to inf
        _err(key, f"the horizon {horizon!r} s is {horizon / dt:.3g} steps of dt = {dt!r} s, more than any run can take")
    n = int(round(horizon / dt))
    if n < 1 or abs(n * dt - horizon) > 1e-9 * horizon:
        _err(key, f"the horizon {horizon!r} s must be a whole number (>= 1) of dt = {dt!r} s")
    return n


#: Bytes one run of the run list takes in memory (its RunSpec with gains and
#: a parameter vector, and its row of the results), a generous estimate.
BYTES_PER_RUN = 4096
#: A sweep planned (at the loop's lower-bound speed, on every core) to take
#: longer than this is refused.
MAX_SWEEP_SECONDS = 24 * 3600.0


def check_size(spath, scenario, cases, axes, levels, draws, horizon, dt) -> None:
    """Refuse, before building it, a sweep whose run list or trajectories would
    not fit in memory or that would run for more than a day, naming the keys."""
    import os

    from hmgen.sim.run import MEMORY_SHARE, SECONDS_PER_STEP, _duration, _size, available_memory

    def points(c):
        mine = [k for k in axes if k != "controller" and GRID_APPLIES[k] in (None, c)]
        return math.prod(len(axes[k]) for k in mine)

    per_level = sum(1 if lv == 0.0 else draws for lv in levels) if levels != [None] else 1
    nruns = sum(points(c) for case in cases for c in axes.get("controller", [case.controller])) * per_level
    dts = axes.get("dt", [dt])
    steps_max = max(horizon / d for d in dts)
    cores = os.cpu_count() or 1
    have = available_memory()
    keys = ", ".join([f"grid.{k} ({len(v)} values)" for k, v in axes.items()]
                     + ([f"uncertainty.draws ({draws})"] if levels != [None] else []))
    list_bytes = float(nruns) * BYTES_PER_RUN
    # Each worker holds one run's trajectories (sim.run.memory_needed per run).
    per_row = 8 * (1 + 6 * scenario.nq + scenario.ndep + 4 * scenario.nq)
    run_bytes = (steps_max + 1) * per_row * cores
    if have is not None and list_bytes > MEMORY_SHARE * have / 2:
        _err("grid" if axes else "uncertainty",
             f"the sweep has {nruns:.4g} runs ({keys}): its run list alone needs about {_size(list_bytes)} and "
             f"{_size(have)} is available; sweep fewer values")
    if have is not None and run_bytes > MEMORY_SHARE * have:
        key = "grid.dt" if "dt" in axes else "simulation.dt"
        _err(key, f"a run of {horizon:g} s at dt = {min(dts):g} s keeps {steps_max + 1:.4g} samples: "
                  f"{_size(run_bytes)} on {cores} worker(s), and {_size(have)} is available; raise the dt "
                  "or shorten simulation.horizon")
    secs = nruns * steps_max * scenario.substeps * SECONDS_PER_STEP / cores
    if secs > MAX_SWEEP_SECONDS:
        _err("grid" if axes else "simulation",
             f"the sweep has {nruns:.4g} runs ({keys}) of up to {steps_max:.4g} steps: at least {_duration(secs)} "
             f"on {cores} core(s) (at {SECONDS_PER_STEP * 1e6:g} us a step; refused beyond "
             f"{_duration(MAX_SWEEP_SECONDS)}), with {_size(list_bytes)} for the run list; sweep fewer values or "
             "shorter runs")


def _recast(scenario_path: Path, doc: dict, case, controller: str, key: str):
    """``case`` run by ``controller`` with the base's [controller.<name>] gains (validated by sim.scenario)."""
    from hmgen.sim.scenario import parse_scenario

    ctrl = doc.get("controller", {})
    if controller not in ctrl:
        _err(key, f"the base scenario has no [controller.{controller}] table to take {controller}'s gains from")
    new = {"name": case.name, "label": case.label, "controller": controller, "model": case.model,
           "control": case.control}
    if controller == "sliding_mode":
        new["boundary_layer"] = bool(ctrl[controller].get("phi", 0.0) > 0)
    d = {k: v for k, v in doc.items() if k not in ("case", "study")}
    d["case"] = [new]
    try:
        return parse_scenario(d, scenario_path.parent, str(scenario_path)).cases[0]
    except HmgenError as exc:
        _err(key, f"cannot recast case {case.name!r} as {controller}: {exc}")


def load_sweep(path: str | Path, scenario: Scenario | None = None) -> tuple[Sweep, Scenario]:
    """Read and validate a sweep file; return it and its base scenario.

    ``scenario`` (optional) is the base already loaded, to skip reading it again.
    """
    from hmgen.runtime.textfile import read_toml

    path = Path(path)
    doc = read_toml(path, "sweep file", InvalidSweepError)
    try:
        return parse_sweep(doc, path, scenario)
    except InvalidSweepError as exc:
        raise InvalidSweepError(f"{path}: {exc}") from None


def parse_sweep(doc: dict, path: Path, scenario: Scenario | None = None) -> tuple[Sweep, Scenario]:
    for k in doc:
        if k not in ("scenario", "cases", "seed", "labels", "simulation", "grid", "uncertainty"):
            _err(k, "unknown key (expected one of scenario, cases, seed, labels, simulation, grid, uncertainty)")
    if "scenario" not in doc:
        _err("scenario", "missing (the base scenario: a file relative to the sweep file, or a packaged name)")
    if not isinstance(doc["scenario"], str):
        _err("scenario", f"must be a path string, got {doc['scenario']!r}")
    spath = (path.parent / doc["scenario"]).resolve()
    if not spath.is_file() and doc["scenario"] in hmgen.scenarios():
        spath = hmgen.scenarios()[doc["scenario"]]  # a packaged scenario, by name
    if scenario is None:
        if not spath.is_file():
            _err("scenario", f"{doc['scenario']!r} is not a file (looked for {spath})")
        try:
            scenario = load_scenario(spath)
        except HmgenError as exc:
            _err("scenario", f"invalid base scenario: {exc}")
    from hmgen.runtime.textfile import read_toml

    base_doc = read_toml(spath, "scenario", InvalidSweepError)
    nq = scenario.nq

    names = [c.name for c in scenario.cases]
    chosen = doc.get("cases", names)
    if not isinstance(chosen, list) or not chosen or not all(isinstance(c, str) for c in chosen):
        _err("cases", f"must be a non-empty list of case names, got {chosen!r}")
    for j, c in enumerate(chosen):
        if c not in names:
            _err(f"cases[{j}]", f"unknown case {c!r} (the base scenario has {', '.join(names)})")
    if len(set(chosen)) != len(chosen):
        _err("cases", "lists a case twice")
    cases = [scenario.case(c) for c in chosen]
    labels = doc.get("labels", {})
    if not isinstance(labels, dict):
        _err("labels", "must be a table of case name = label")
    for k, v in labels.items():
        if k not in chosen:
            _err(f"labels.{k}", f"not a case of this sweep ({', '.join(chosen)})")
        if not isinstance(v, str) or not v.strip() or "\n" in v:
            _err(f"labels.{k}", f"must be a non-empty single-line string, got {v!r}")

    sim = doc.get("simulation", {})
    if not isinstance(sim, dict):
        _err("simulation", "must be a table")
    for k in sim:
        if k not in ("horizon", "dt"):
            _err(f"simulation.{k}", "unknown key (expected horizon, dt)")
    horizon = _number(sim["horizon"], "simulation.horizon", positive=True) if "horizon" in sim else scenario.horizon
    dt = _number(sim["dt"], "simulation.dt", positive=True) if "dt" in sim else scenario.dt
    _steps(horizon, dt, "simulation.horizon")

    grid = doc.get("grid", {})
    if not isinstance(grid, dict):
        _err("grid", "must be a table")
    axes: dict[str, list] = {}
    for k in grid:
        key = f"grid.{k}"
        if k not in GRID_KEYS:
            _err(key, f"unknown quantity (expected one of {', '.join(GRID_KEYS)})")
        vals = _list(grid, k, key)
        if k == "dt":
            axes[k] = [_number(v, f"{key}[{j}]", positive=True) for j, v in enumerate(vals)]
            for j, v in enumerate(axes[k]):
                _steps(horizon, v, f"{key}[{j}]")
        elif k == "phi":
            axes[k] = [_number(v, f"{key}[{j}]", nonneg=True) for j, v in enumerate(vals)]
        elif k == "controller":
            for j, v in enumerate(vals):
                if v not in GAIN_KEYS:
                    _err(f"{key}[{j}]", f"unknown controller {v!r} (expected one of {', '.join(GAIN_KEYS)})")
            axes[k] = list(vals)
        else:
            axes[k] = [_gain_vector(v, f"{key}[{j}]", nq) for j, v in enumerate(vals)]

    _, meta, _ = mechanism_meta(scenario.mechanism)
    pmeta = meta["parameters"]
    param_names = tuple(p["name"] for p in pmeta)
    unc = doc.get("uncertainty")
    levels, draws, dist, perturbed, seed = [None], 1, None, (), None
    if unc is not None:
        if not isinstance(unc, dict):
            _err("uncertainty", "must be a table")
        for k in unc:
            if k not in ("levels", "draws", "distribution", "parameters"):
                _err(f"uncertainty.{k}", "unknown key (expected levels, draws, distribution, parameters)")
        for k in ("levels", "draws"):
            if k not in unc:
                _err(f"uncertainty.{k}", "missing")
        levels = [_number(v, f"uncertainty.levels[{j}]", nonneg=True)
                  for j, v in enumerate(_list(unc, "levels", "uncertainty.levels"))]
        if len(set(levels)) != len(levels):
            _err("uncertainty.levels", "lists a level twice")
        draws = unc["draws"]
        if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
            _err("uncertainty.draws", f"must be an integer >= 1, got {draws!r}")
        dist = unc.get("distribution", "uniform")
        if dist not in DISTRIBUTIONS:
            _err("uncertainty.distribution", f"unknown distribution {dist!r} (expected one of "
                                             f"{', '.join(DISTRIBUTIONS)})")
        default = [p["name"] for p in pmeta if p["role"] != "gravity"]
        perturbed = unc.get("parameters", default)
        if not isinstance(perturbed, list) or not perturbed:
            _err("uncertainty.parameters", f"must be a non-empty list of parameter names, got {perturbed!r}")
        for j, n in enumerate(perturbed):
            if n not in param_names:
                _err(f"uncertainty.parameters[{j}]", f"unknown parameter {n!r} (expected one of "
                                                     f"{', '.join(param_names)})")
        perturbed = tuple(perturbed)
        if "seed" not in doc:
            _err("seed", "missing (required with [uncertainty], so the draws can be repeated)")
    if "seed" in doc:
        seed = doc["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            _err("seed", f"must be an integer >= 0, got {seed!r}")

    idx = [param_names.index(n) for n in perturbed]
    p_plant = np.asarray(scenario.p_plant, dtype=np.float64)

    def estimate(level, draw, own):
        if level is None:
            return tuple(float(x) for x in own)
        rng = np.random.default_rng([seed, draw])
        u = rng.uniform(-1.0, 1.0, len(idx)) if dist == "uniform" else rng.standard_normal(len(idx))
        p = p_plant.copy()
        p[idx] = p_plant[idx] * (1.0 + level * u)
        return tuple(float(x) for x in p)

    check_size(spath, scenario, cases, axes, levels, draws, horizon, dt)
    runs: list[RunSpec] = []
    for case in cases:
        names_ = [k for k in axes if k != "controller"]
        for ctrl in axes.get("controller", [case.controller]):
            c = case if ctrl == case.controller else _recast(spath, base_doc, case, ctrl, "grid.controller")
            mine = [k for k in names_ if GRID_APPLIES[k] in (None, c.controller)]
            for point in itertools.product(*(axes[k] for k in mine)):
                vals = dict(zip(mine, point))
                gains = dict(c.gains)
                bl = c.boundary_layer
                for k, v in vals.items():
                    if k in ("Kp", "Kv", "P", "Ks", "phi"):
                        gains[k] = v
                if "phi" in vals:
                    bl = vals["phi"] > 0.0
                run_dt = vals.get("dt", dt)
                for level in levels:
                    for draw in ([0] if level == 0.0 else range(draws)) if level is not None else [None]:
                        runs.append(RunSpec(len(runs), c.name, labels.get(c.name, c.label), c.controller, c.control, bl, gains,
                                            run_dt, horizon, level, draw, estimate(level, draw, c.p_model)))
    sweep = Sweep(path.resolve(), spath, seed, dist, perturbed, param_names, nq, tuple(runs))
    return sweep, scenario
