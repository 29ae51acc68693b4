"""Scenario files: what to simulate, validated once on load.

A scenario (see ``sim/scenarios/paper.toml`` for a commented example) holds

``mechanism``     optional: a generated mechanism's name (default: the
                  registry's first, the paper's five-bar); its ``*_meta.json``
                  gives ``nq``, the length of every per-joint vector below,
                  and the names of the trajectory tables;
``[simulation]``  horizon [s], dt [s] (control period), substeps, mode,
                  output_every (decimation of the saved trajectories);
``[models]``      named parameter files (paths relative to the scenario's
                  folder); ``plant`` is the simulated machine, the others
                  are models a controller may use;
``[trajectory.<q>]``  one table per independent coordinate (``q1``, ``q2``
                  for the five-bar): offset [rad], rate [rad/s] and sine
                  terms amplitude [rad], omega [rad/s], phase [rad];
``[initial]``     q_offset [rad], dq_offset [rad/s] from the desired start;
``[controller.computed_torque]``  Kp [1/s^2], Kv [1/s];
``[controller.sliding_mode]``     P [1/s], Ks [N m], phi [rad/s], and eta
                  [N m], the margin of the paper's condition (31) (used by
                  the report only, not by the law);
``[controller.adaptive]``  Slotine-Li: P [1/s] (surface s = de + P e), KD
                  [N m s/rad] (damping on s), per independent joint, and
                  Gamma, the adaptation gain per base parameter (the meta's
                  ``theta``, [theta_i^2 / J], >= 0); optionally theta_min
                  and theta_max (both, per base parameter, in its units):
                  the estimate is projected onto that box;
``[[case]]``      name, label (for figures and the report), controller,
                  model, control, boundary_layer, and optionally the
                  controller's gains (Kp, Kv or P, Ks, phi or P, KD, Gamma)
                  to override its ``[controller.*]`` table for this case
                  alone; an adaptive case starts its estimate at the base
                  parameters of ``model`` and takes the geometry and g
                  from ``geometry`` (a key of [models], default ``model``):
                  it adapts the inertial parameters only;
``[study]``       optional: model and phi_sweep [rad/s], sampled sliding mode
                  re-run at each boundary layer (0 = sgn) for the report;
``[load]``        optional: a process force on the mechanism's output point
                  (its meta's ``output``): force [N] (x, y), period [s]
                  (0: not periodic), start, stop and ramp [s] of the
                  window it acts in; it acts on the plant only;
``[actuators]``   optional, off by default: joint friction of the plant
                  (viscous [N m s/rad], coulomb [N m], per independent
                  joint, smooth Coulomb tanh(dq / coulomb_eps), coulomb_eps
                  [rad/s]) and torque limits tau_max [N m] (0 = none);
``[sensors]``     optional, off by default: what ``measured_signals``
                  logs - counts_per_rev (encoder quantisation of q, 0 =
                  none), torque_sigma [N m] per joint (Gaussian noise on the
                  logged torque), delay_samples, seed; the controllers see
                  the true state;
``[cv_motor]``    optional: the CV joint driven by an induction motor with a
                  flywheel instead of the controller (sim/cv_motor.py);
``[report]``      optional: ``paper`` (``"yu2006"``: the scenario reproduces
                  that paper, which unlocks the report's sentences about it)
                  and ``[report.models]``, a description per model key.

Every rule broken raises :class:`InvalidScenarioError` naming the key
(``simulation.dt``, ``case[2].controller``, ...).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmgen.runtime.cloop import MAX_SINES, Trajectory  # noqa: F401  (the C loop's own; named here too)
from hmgen.runtime.errors import InvalidParametersError, InvalidScenarioError
from hmgen.runtime.measured_csv import coordinate_units
from .cv_motor import parse_cv_motor
from hmgen.runtime.params import load_params

CONTROLLERS = ("computed_torque", "sliding_mode", "adaptive")
CONTROL_MODES = ("sampled", "continuous")
#: The gains of the fixed-model laws (studies.sweeping tabulates these).
GAIN_KEYS = {"computed_torque": ("Kp", "Kv"), "sliding_mode": ("P", "Ks", "phi")}
#: Every law's gains; Gamma has one entry per base parameter, the others one per joint.
CASE_GAIN_KEYS = {**GAIN_KEYS, "adaptive": ("P", "KD", "Gamma")}
#: The adaptive law's optional projection box (both or neither), per base parameter.
BOUND_KEYS = ("theta_min", "theta_max")
PAPERS = ("yu2006",)


@dataclass(frozen=True)
class ModelFile:
    """One ``[models]`` entry: where its parameter file is and what it held."""

    key: str
    given: str        # as written in the scenario (or passed with --params)
    path: Path        # resolved
    sha256: str       # of the bytes that were loaded
    overridden: bool  # replaced on the command line (--params)


@dataclass(frozen=True, eq=False)
class Case:
    name: str
    controller: str          # one of CONTROLLERS
    model: str               # key of [models]
    model_path: Path
    p_model: np.ndarray      # (np,)
    control: str             # one of CONTROL_MODES
    boundary_layer: bool     # sliding mode: sat(s/phi) instead of sgn(s)
    gains: dict              # Kp, Kv or P, Ks, phi (phi = 0 when boundary_layer is false) or P, KD, Gamma
    label: str = ""          # for people: figures and the report (default: name)
    geometry: str = ""       # adaptive: key of [models] whose lengths and g the law uses ("" = model)
    p_geometry: np.ndarray | None = None  # (np,) adaptive: that file's values (None = p_model)
    theta_hat0: tuple | None = None       # adaptive: initial estimate (None: base parameters of p_model)


@dataclass(frozen=True)
class Load:
    """A process force on the output point: ``force`` [N] times a window
    over [start, stop] (mod ``period`` when it is > 0) with smooth ramps."""

    point: str
    force: tuple[float, float]  # N, (x, y)
    period: float               # s, 0 = not periodic
    start: float                # s
    stop: float                 # s
    ramp: float                 # s


@dataclass(frozen=True)
class Actuation:
    """[actuators]: plant friction per independent joint and torque limits."""

    viscous: tuple[float, ...]   # N m s/rad
    coulomb: tuple[float, ...]   # N m
    coulomb_eps: float           # rad/s
    tau_max: tuple[float, ...]   # N m, 0 = unlimited


@dataclass(frozen=True)
class Sensors:
    """[sensors]: the measurement channel that ``measured_signals`` applies to a run."""

    counts_per_rev: int = 0                       # 0 = exact angles
    torque_sigma: tuple[float, ...] | float = 0.0  # N m (one per joint, or one for all)
    delay_samples: int = 0                        # torque samples behind the angles
    seed: int = 0


@dataclass(frozen=True, eq=False)
class Scenario:
    source: str
    horizon: float           # s
    dt: float                # s, control period
    substeps: int            # RK4 steps per period
    nsteps: int              # control periods in the horizon
    mode: int                # +1 / -1, or a bit mask over the dyads (the meta's "modes")
    output_every: int        # decimation of trajectories.npz
    plant_path: Path
    p_plant: np.ndarray      # (np,)
    trajectory: Trajectory
    q_offset: tuple[float, ...]
    dq_offset: tuple[float, ...]
    cases: tuple[Case, ...]
    phi_sweep: tuple[Case, ...] = ()  # [study]: sampled sliding mode at several boundary layers
    mechanism: str = ""                # the generated mechanism (parse_scenario always sets it)
    nq: int = 2                        # independent coordinates (from the mechanism's meta)
    q_names: tuple[str, ...] = ("q1", "q2")
    q_dep_names: tuple[str, ...] = ("q3", "q4")
    q_units: tuple[str, ...] = ("rad", "rad")  # of q_names, from the meta's coordinates
    models: dict = field(default_factory=dict)  # key -> ModelFile
    eta: tuple[float, ...] | None = None        # N m, condition (31)'s margin
    paper: str | None = None                    # [report].paper
    model_notes: dict = field(default_factory=dict)  # [report.models]
    base_dir: Path = Path(".")                  # relative paths resolve against it
    load: "Load | None" = None                  # [load]: process force on the output point
    mode_encoding: str = "sign"                 # the meta's: "sign" (+-1) or "bitmask" (one bit per dyad)
    actuation: "Actuation | None" = None        # [actuators]: plant friction, torque limits
    sensors: "Sensors | None" = None            # [sensors]: measurement channel for CSV export
    cv_motor: "object | None" = None            # [cv_motor]: sim.cv_motor.CvMotor

    @property
    def ndep(self) -> int:
        return len(self.q_dep_names)

    @property
    def reproduces_paper(self) -> str | None:
        """``[report].paper``, unless a parameter file was replaced with --params
        (then the experiment is no longer the paper's)."""
        if self.paper is None or any(m.overridden for m in self.models.values()):
            return None
        return self.paper

    def initial_state(self) -> np.ndarray:
        """``[q, dq]`` at t = 0, shape (2 nq,) [rad, rad/s]."""
        q, dq, _ = self.trajectory.evaluate(0.0)
        return np.concatenate([q + np.array(self.q_offset), dq + np.array(self.dq_offset)])

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


def mechanism_meta(name: str | None = None) -> tuple[str, dict, Path]:
    """``(name, meta, meta_path)`` of a generated mechanism (default: the registry's first).

    Raises InvalidScenarioError naming ``mechanism`` for an unknown name or a
    mechanism whose code has not been generated.
    """
    # codegen.cbuild is the standard-library-only module that owns the build
    # names; sim/ imports nothing else from codegen/.
    from hmgen.codegen import cbuild

    known = cbuild.mechanisms()
    name = name or cbuild.default_mechanism()
    if name not in known:
        _err("mechanism", f"unknown mechanism {name!r} (expected one of {', '.join(known)})")
    path = cbuild.paths(name).meta
    try:
        with open(path, encoding="utf-8") as fh:
            meta = json.load(fh)
    except OSError as exc:
        _err("mechanism", f"no generated contract for {name!r}: cannot read {path} ({exc.strerror}); run `make derive`")
    return name, meta, path


def meta_dimensions(meta: dict) -> tuple[int, tuple[str, ...], tuple[str, ...]]:
    """``(nq, q_ind names, q_dep names)``; reads ``dimensions.nq`` (docs/contract.md) or the older top-level ``nq``."""
    dims = meta.get("dimensions") or meta
    nq = int(dims["nq"])
    q_ind = tuple(meta.get("q_ind") or (f"q{i + 1}" for i in range(nq)))
    q_dep = tuple(meta.get("q_dep") or ())
    if len(q_ind) != nq:
        raise InvalidScenarioError(f"mechanism: meta lists {len(q_ind)} independent coordinates but nq = {nq}")
    return nq, q_ind, q_dep


# --------------------------------------------------------------------- checks
def _err(key: str, rule: str):
    raise InvalidScenarioError(f"{key}: {rule}")


def _table(doc: dict, key: str, name: str, required: bool = True) -> dict | None:
    if key not in doc:
        if required:
            _err(name, "missing")
        return None
    v = doc[key]
    if not isinstance(v, dict):
        _err(name, f"wrong type: must be a table, got {type(v).__name__}")
    return v


def _no_unknown(tab: dict, allowed, prefix: str):
    for k in tab:
        if k not in allowed:
            _err(f"{prefix}.{k}" if prefix else k, f"unknown key (expected one of {', '.join(allowed)})")


def _float(tab: dict, key: str, name: str, default=None) -> float:
    if key not in tab:
        if default is None:
            _err(name, "missing")
        return float(default)
    v = tab[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        _err(name, f"wrong type: must be a number, got {type(v).__name__} {v!r}")
    x = _as_double(v, name)
    if not math.isfinite(x):
        _err(name, f"non-finite value {v!r}")
    return x


#: Largest |q_des| over the horizon a scenario may ask for (rad, or m for a slider).
MAX_ANGLE = 1e9


def _as_double(v, name: str) -> float:
    """``float(v)``, or an InvalidScenarioError naming ``name`` for an integer too large for a double."""
    try:
        return float(v)
    except OverflowError:
        _err(name, f"{str(v)[:12]}... ({len(str(v))} digits) is too large for a double "
                   f"(at most {sys.float_info.max:.3g})")


def _int(tab: dict, key: str, name: str, default=None) -> int:
    if key not in tab:
        if default is None:
            _err(name, "missing")
        return int(default)
    v = tab[key]
    if isinstance(v, bool) or not isinstance(v, int):
        _err(name, f"wrong type: must be an integer, got {type(v).__name__} {v!r}")
    return v


def _str(tab: dict, key: str, name: str, default=None) -> str:
    if key not in tab:
        if default is None:
            _err(name, "missing")
        return default
    v = tab[key]
    if not isinstance(v, str):
        _err(name, f"wrong type: must be a string, got {type(v).__name__} {v!r}")
    return v


def _vector(tab: dict, key: str, name: str, length: int | None, default=None) -> tuple[float, ...]:
    if key not in tab:
        if default is None:
            _err(name, "missing")
        return tuple(default)
    v = tab[key]
    if not isinstance(v, list):
        _err(name, f"wrong type: must be an array of numbers, got {type(v).__name__} {v!r}")
    if length is not None and len(v) != length:
        _err(name, f"wrong length: must have {length} elements, got {len(v)}")
    out = []
    for j, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            _err(f"{name}[{j}]", f"wrong type: must be a number, got {type(x).__name__} {x!r}")
        value = _as_double(x, f"{name}[{j}]")
        if not math.isfinite(value):
            _err(f"{name}[{j}]", f"non-finite value {x!r}")
        out.append(value)
    return tuple(out)


def _gains(vec: tuple[float, ...], name: str) -> tuple[float, ...]:
    for j, x in enumerate(vec):
        if x < 0.0:
            _err(f"{name}[{j}]", f"negative gain {x!r} (gains must be >= 0)")
    return vec


def _model_files(models: dict, base_dir: Path, overridden, mechanism: str, meta: dict) -> tuple[dict, dict]:
    """Resolve, hash and load every ``[models]`` file; a path error names its key and where it was looked for."""
    files: dict[str, ModelFile] = {}
    values: dict[str, np.ndarray] = {}
    for k in models:
        key = f"models.{k}"
        given = _str(models, k, key)
        path = Path(given) if Path(given).is_absolute() else base_dir / given
        path = path.resolve()
        where = ("given with --params" if k in overridden else
                 f"relative paths resolve against the scenario's folder {base_dir.resolve()}")
        if not path.is_file():
            why = "does not exist" if not path.exists() else "is not a file"
            _err(key, f"parameter file {given!r} {why} (looked for {path}; {where})")
        try:
            data = path.read_bytes()
        except OSError as exc:
            _err(key, f"cannot read parameter file {path}: {exc.strerror} ({where})")
        try:
            values[k] = load_params(path, mechanism, meta=meta)
        except InvalidParametersError as exc:
            raise InvalidParametersError(f"{key}: {exc}") from None
        files[k] = ModelFile(k, given, path, hashlib.sha256(data).hexdigest(), k in overridden)
    return files, values


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _case_gains(c: dict, controller: str, gains: dict, nq: int, pre: str, ntheta: int = 0) -> dict:
    """The controller table's gains with this case's own overrides applied."""
    for k in dict.fromkeys(k for ks in CASE_GAIN_KEYS.values() for k in ks):
        if k in c and k not in CASE_GAIN_KEYS[controller]:
            first, *more = [o for o, ks in CASE_GAIN_KEYS.items() if k in ks]
            also = "".join(f"so does {_article(o)} {o} case; " for o in more)
            _err(f"{pre}.{k}",
                 f"only {_article(first)} {first} case takes {k} ({also}this case's controller is {controller!r})")
    g = dict(gains.get(controller, {}))
    for k in CASE_GAIN_KEYS[controller]:
        if k not in c:
            continue
        if k == "phi":
            g[k] = _float(c, k, f"{pre}.{k}")
            if g[k] < 0.0:
                _err(f"{pre}.{k}", f"negative gain {g[k]!r} (boundary layer must be >= 0 rad/s)")
        else:
            g[k] = _gains(_vector(c, k, f"{pre}.{k}", ntheta if k == "Gamma" else nq), f"{pre}.{k}")
    missing = [k for k in CASE_GAIN_KEYS[controller] if k not in g and k != "phi"]
    if missing:
        _err(f"controller.{controller}", f"missing (gains {', '.join(missing)} for {pre}, controller {controller!r})")
    if controller == "sliding_mode":
        g.setdefault("phi", 0.0)
    return g


def parse_scenario(doc: dict, base_dir: str | Path = ".", source: str = "<scenario>", *,
                   meta: dict | None = None, overridden=()) -> Scenario:
    """Validate a parsed scenario document.

    Parameters
    ----------
    doc : dict
        The parsed TOML (not modified).
    base_dir : path
        Folder that relative ``[models]`` paths resolve against (the
        scenario file's folder for :func:`load_scenario`).
    source : str
        Name for messages and the report.
    meta : dict, optional
        The mechanism's generated ``*_meta.json``; default: read the one of
        ``doc["mechanism"]`` through :mod:`codegen.cbuild`.
    overridden : iterable of str
        ``[models]`` keys whose file was replaced on the command line.
    """
    base_dir = Path(base_dir)
    overridden = frozenset(overridden)
    _no_unknown(doc, ("mechanism", "simulation", "models", "trajectory", "initial", "controller", "case", "study",
                      "load", "report", "actuators", "sensors", "cv_motor"), "")
    mech_name = _str(doc, "mechanism", "mechanism", "") or None
    if meta is None:
        mech_name, meta, _ = mechanism_meta(mech_name)
    else:
        from hmgen.codegen import cbuild

        mech_name = mech_name or meta.get("prefix") or cbuild.default_mechanism()
    nq, q_names, q_dep_names = meta_dimensions(meta)

    sim = _table(doc, "simulation", "simulation")
    _no_unknown(sim, ("horizon", "dt", "substeps", "mode", "output_every"), "simulation")
    horizon = _float(sim, "horizon", "simulation.horizon")
    if horizon <= 0.0:
        _err("simulation.horizon", f"must be > 0 s, got {horizon!r}")
    dt = _float(sim, "dt", "simulation.dt")
    if dt <= 0.0:
        _err("simulation.dt", f"must be > 0 s, got {dt!r}")
    if not horizon / dt < 2.0**62:  # also catches an overflow to inf
        _err("simulation.horizon", f"{horizon:g} s at dt = {dt:g} s is {horizon / dt:.3g} steps, more than the "
                                   f"C loop counts (2^62) and than any machine could run")
    nsteps = int(round(horizon / dt))
    if nsteps < 1 or abs(nsteps * dt - horizon) > 1e-9 * horizon:
        _err("simulation.horizon", f"must be a whole number (>= 1) of dt = {dt!r} s, got {horizon!r} s")
    substeps = _int(sim, "substeps", "simulation.substeps", 1)
    if substeps < 1:
        _err("simulation.substeps", f"must be >= 1, got {substeps}")
    if substeps > 2**31 - 1:
        _err("simulation.substeps", f"must be at most {2**31 - 1} (the C loop's int), got {substeps}")
    mode_values = tuple(int(m) for m in meta.get("modes", {"values": [1, -1]})["values"])
    mode = _int(sim, "mode", "simulation.mode", mode_values[0])
    if mode not in mode_values:
        rule = "+1 or -1" if mode_values == (1, -1) else (
            f"a bit mask from 0 to {max(mode_values)} (bit j set: dyad j on its -1 branch)")
        _err("simulation.mode", f"must be {rule}, got {mode}")
    output_every = _int(sim, "output_every", "simulation.output_every", 1)
    if output_every < 1:
        _err("simulation.output_every", f"must be >= 1, got {output_every}")

    models = _table(doc, "models", "models")
    if "plant" not in models:
        _err("models.plant", "missing")
    model_files, model_p = _model_files(models, base_dir, overridden, mech_name, meta)
    model_paths = {k: f.path for k, f in model_files.items()}

    tr = _table(doc, "trajectory", "trajectory")
    _no_unknown(tr, q_names, "trajectory")
    offs, rates, amps, oms, phs = [], [], [], [], []
    for qn in q_names:
        pre = f"trajectory.{qn}"
        t = _table(tr, qn, pre)
        _no_unknown(t, ("offset", "rate", "amplitude", "omega", "phase"), pre)
        offs.append(_float(t, "offset", f"{pre}.offset"))
        rates.append(_float(t, "rate", f"{pre}.rate"))
        a = _vector(t, "amplitude", f"{pre}.amplitude", None, ())
        if len(a) > MAX_SINES:
            _err(f"{pre}.amplitude", f"wrong length: at most {MAX_SINES} sine terms, got {len(a)}")
        w = _vector(t, "omega", f"{pre}.omega", len(a), [0.0] * len(a) if not a else None)
        ph = _vector(t, "phase", f"{pre}.phase", len(a), [0.0] * len(a))
        amps.append(a)
        oms.append(w)
        phs.append(ph)
        # Bounds of |q_des|, |ddq_des| over the horizon: a path that reaches
        # 1e9 rad keeps less than 1e-7 rad of a double's resolution, and one
        # whose acceleration overflows cannot be tracked by any law.
        reach = abs(offs[-1]) + abs(rates[-1]) * horizon + sum(abs(x) for x in a)
        if reach > MAX_ANGLE:
            key = f"{pre}.rate" if abs(rates[-1]) * horizon > MAX_ANGLE / 2 else (
                f"{pre}.offset" if abs(offs[-1]) > MAX_ANGLE / 2 else f"{pre}.amplitude")
            _err(key, f"the desired {qn} reaches {reach:.3g} over the {horizon:g} s horizon, beyond "
                      f"{MAX_ANGLE:g} where a double resolves it to no better than "
                      f"{math.ulp(MAX_ANGLE):.2g}; an absurd rate, offset or amplitude?")
        for j, (aj, wj) in enumerate(zip(a, w)):
            if not math.isfinite(abs(aj) * wj * wj):
                _err(f"{pre}.omega[{j}]", f"amplitude {aj:g} x omega {wj:g}^2: the desired acceleration "
                                          "overflows a double")
    traj = Trajectory(tuple(offs), tuple(rates), tuple(amps), tuple(oms), tuple(phs))

    ini = _table(doc, "initial", "initial", required=False) or {}
    _no_unknown(ini, ("q_offset", "dq_offset"), "initial")
    q_off = _vector(ini, "q_offset", "initial.q_offset", nq, (0.0,) * nq)
    dq_off = _vector(ini, "dq_offset", "initial.dq_offset", nq, (0.0,) * nq)

    ctrl = _table(doc, "controller", "controller", required=False) or {}
    _no_unknown(ctrl, CONTROLLERS, "controller")
    gains: dict[str, dict] = {}
    eta = None
    if "computed_torque" in ctrl:
        pre = "controller.computed_torque"
        g = _table(ctrl, "computed_torque", pre)
        _no_unknown(g, ("Kp", "Kv"), pre)
        gains["computed_torque"] = {
            "Kp": _gains(_vector(g, "Kp", f"{pre}.Kp", nq), f"{pre}.Kp"),
            "Kv": _gains(_vector(g, "Kv", f"{pre}.Kv", nq), f"{pre}.Kv"),
        }
    if "sliding_mode" in ctrl:
        pre = "controller.sliding_mode"
        g = _table(ctrl, "sliding_mode", pre)
        _no_unknown(g, ("P", "Ks", "phi", "eta"), pre)
        phi = _float(g, "phi", f"{pre}.phi", 0.0)
        if phi < 0.0:
            _err(f"{pre}.phi", f"negative gain {phi!r} (boundary layer must be >= 0 rad/s)")
        gains["sliding_mode"] = {
            "P": _gains(_vector(g, "P", f"{pre}.P", nq), f"{pre}.P"),
            "Ks": _gains(_vector(g, "Ks", f"{pre}.Ks", nq), f"{pre}.Ks"),
            "phi": phi,
        }
        if "eta" in g:
            eta = _gains(_vector(g, "eta", f"{pre}.eta", nq), f"{pre}.eta")
    ntheta = int((meta.get("dimensions") or meta).get("ntheta", len(meta.get("theta", ()))))
    if "adaptive" in ctrl:
        pre = "controller.adaptive"
        g = _table(ctrl, "adaptive", pre)
        _no_unknown(g, CASE_GAIN_KEYS["adaptive"] + BOUND_KEYS, pre)
        gains["adaptive"] = {
            "P": _gains(_vector(g, "P", f"{pre}.P", nq), f"{pre}.P"),
            "KD": _gains(_vector(g, "KD", f"{pre}.KD", nq), f"{pre}.KD"),
            "Gamma": _gains(_vector(g, "Gamma", f"{pre}.Gamma", ntheta), f"{pre}.Gamma"),
            **_bounds(g, pre, ntheta),
        }

    raw_cases = doc.get("case")
    if raw_cases is None:
        _err("case", "missing (at least one [[case]])")
    if not isinstance(raw_cases, list) or not raw_cases or not all(isinstance(c, dict) for c in raw_cases):
        _err("case", "wrong type: must be an array of tables [[case]]")
    cases: list[Case] = []
    case_keys = ("name", "label", "controller", "model", "control", "boundary_layer", "geometry") + tuple(
        dict.fromkeys(k for ks in CASE_GAIN_KEYS.values() for k in ks)) + BOUND_KEYS
    for j, c in enumerate(raw_cases):
        pre = f"case[{j}]"
        _no_unknown(c, case_keys, pre)
        name = _str(c, "name", f"{pre}.name")
        if not re.fullmatch(r"[A-Za-z0-9_]+", name):
            _err(f"{pre}.name", f"must match [A-Za-z0-9_]+, got {name!r}")
        if any(x.name == name for x in cases):
            _err(f"{pre}.name", f"duplicate case name {name!r}")
        label = _str(c, "label", f"{pre}.label", name)
        if not label.strip() or "\n" in label:
            _err(f"{pre}.label", f"must be a non-empty single line, got {label!r}")
        controller = _str(c, "controller", f"{pre}.controller")
        if controller not in CONTROLLERS:
            _err(f"{pre}.controller", f"unknown controller {controller!r} (expected one of {', '.join(CONTROLLERS)})")
        model = _str(c, "model", f"{pre}.model")
        if model not in model_paths:
            _err(f"{pre}.model", f"unknown model {model!r} (expected a key of [models]: {', '.join(model_paths)})")
        control = _str(c, "control", f"{pre}.control", "sampled")
        if control not in CONTROL_MODES:
            _err(f"{pre}.control", f"unknown control {control!r} (expected one of {', '.join(CONTROL_MODES)})")
        bl = c.get("boundary_layer", False)
        if not isinstance(bl, bool):
            _err(f"{pre}.boundary_layer", f"wrong type: must be true or false, got {bl!r}")
        if bl and controller != "sliding_mode":
            _err(f"{pre}.boundary_layer", "only a sliding_mode case has a boundary layer")
        g = _case_gains(c, controller, gains, nq, pre, ntheta)
        if any(k in c for k in BOUND_KEYS):
            if controller != "adaptive":
                _err(f"{pre}.{next(k for k in BOUND_KEYS if k in c)}", "only an adaptive case takes bounds")
            g.update(_bounds(c, pre, ntheta))
        geometry = _str(c, "geometry", f"{pre}.geometry", "")
        if geometry and controller != "adaptive":
            _err(f"{pre}.geometry", "only an adaptive case takes a separate geometry")
        if geometry and geometry not in model_paths:
            _err(f"{pre}.geometry",
                 f"unknown model {geometry!r} (expected a key of [models]: {', '.join(model_paths)})")
        if controller == "sliding_mode":
            if bl and not g["phi"] > 0.0:
                where = f"{pre}.phi" if "phi" in c else "controller.sliding_mode.phi"
                _err(where, f"must be > 0 rad/s for {pre} (boundary_layer = true)")
            if not bl:
                g["phi"] = 0.0
        extra = {}
        if controller == "adaptive":
            extra = {"geometry": geometry or model, "p_geometry": model_p[geometry or model]}
        cases.append(Case(name, controller, model, model_paths[model], model_p[model], control, bl, g, label, **extra))

    study = _table(doc, "study", "study", required=False)
    sweep: tuple[Case, ...] = ()
    if study is not None:
        _no_unknown(study, ("model", "phi_sweep"), "study")
        if "sliding_mode" not in gains:
            _err("controller.sliding_mode", "missing (needed by study.phi_sweep)")
        model = _str(study, "model", "study.model")
        if model not in model_paths:
            _err("study.model", f"unknown model {model!r} (expected a key of [models]: {', '.join(model_paths)})")
        phis = _gains(_vector(study, "phi_sweep", "study.phi_sweep", None), "study.phi_sweep")
        sweep = tuple(
            Case(f"phi_{j}", "sliding_mode", model, model_paths[model], model_p[model], "sampled", phi > 0.0,
                 dict(gains["sliding_mode"], phi=phi), f"phi = {phi:g} rad/s")
            for j, phi in enumerate(phis))

    load = _load(doc, meta)

    rep = _table(doc, "report", "report", required=False) or {}
    _no_unknown(rep, ("paper", "models"), "report")
    paper = _str(rep, "paper", "report.paper", "") or None
    if paper is not None and paper not in PAPERS:
        _err("report.paper", f"unknown paper {paper!r} (expected one of {', '.join(PAPERS)})")
    notes = _table(rep, "models", "report.models", required=False) or {}
    for k in notes:
        if k not in model_paths:
            _err(f"report.models.{k}", f"not a key of [models] ({', '.join(model_paths)})")
        _str(notes, k, f"report.models.{k}")
    # A description of a file says nothing about the file that replaced it.
    notes = {k: v for k, v in notes.items() if k not in overridden}

    return Scenario(source=source, horizon=horizon, dt=dt, substeps=substeps, nsteps=nsteps, mode=mode,
                    output_every=output_every, plant_path=model_paths["plant"], p_plant=model_p["plant"],
                    trajectory=traj, q_offset=q_off, dq_offset=dq_off, cases=tuple(cases), phi_sweep=sweep,
                    mechanism=mech_name, nq=nq, q_names=q_names, q_dep_names=q_dep_names, models=model_files,
                    q_units=coordinate_units(meta, q_names),
                    eta=eta, paper=paper, model_notes=notes, base_dir=base_dir.resolve(), load=load,
                    mode_encoding=meta.get("modes", {}).get("encoding", "sign"),
                    actuation=_actuation(doc, nq), sensors=_sensors(doc, nq),
                    cv_motor=parse_cv_motor(doc, meta, q_names, traj))


def _bounds(tab: dict, pre: str, ntheta: int) -> dict:
    """theta_min / theta_max of a table: both or neither, theta_min <= theta_max."""
    given = [k for k in BOUND_KEYS if k in tab]
    if not given:
        return {}
    if len(given) == 1:
        other = next(k for k in BOUND_KEYS if k not in tab)
        _err(f"{pre}.{other}", f"missing (the projection box needs both {' and '.join(BOUND_KEYS)})")
    lo = _vector(tab, "theta_min", f"{pre}.theta_min", ntheta)
    hi = _vector(tab, "theta_max", f"{pre}.theta_max", ntheta)
    for i, (a, b) in enumerate(zip(lo, hi)):
        if not a <= b:
            _err(f"{pre}.theta_max[{i}]", f"must be >= theta_min[{i}] = {a!r}, got {b!r}")
    return {"theta_min": lo, "theta_max": hi}


def _nonneg(vec, name):
    for i, v in enumerate(vec):
        if not v >= 0.0:
            _err(f"{name}[{i}]", f"must be >= 0, got {v}")
    return vec


def _actuation(doc: dict, nq: int) -> Actuation | None:
    tab = _table(doc, "actuators", "actuators", required=False)
    if tab is None:
        return None
    _no_unknown(tab, ("viscous", "coulomb", "coulomb_eps", "tau_max"), "actuators")
    zero = (0.0,) * nq
    viscous = _nonneg(_vector(tab, "viscous", "actuators.viscous", nq, zero), "actuators.viscous")
    coulomb = _nonneg(_vector(tab, "coulomb", "actuators.coulomb", nq, zero), "actuators.coulomb")
    eps = _float(tab, "coulomb_eps", "actuators.coulomb_eps", 0.01)
    if not eps > 0.0:
        _err("actuators.coulomb_eps", f"must be > 0 rad/s, got {eps}")
    tau_max = _nonneg(_vector(tab, "tau_max", "actuators.tau_max", nq, zero), "actuators.tau_max")
    return Actuation(viscous, coulomb, eps, tau_max)


def _sensors(doc: dict, nq: int) -> Sensors | None:
    tab = _table(doc, "sensors", "sensors", required=False)
    if tab is None:
        return None
    _no_unknown(tab, ("counts_per_rev", "torque_sigma", "delay_samples", "seed"), "sensors")
    counts = _int(tab, "counts_per_rev", "sensors.counts_per_rev", 0)
    if counts < 0:
        _err("sensors.counts_per_rev", f"must be >= 0 (0: exact), got {counts}")
    sigma = _nonneg(_vector(tab, "torque_sigma", "sensors.torque_sigma", nq, (0.0,) * nq), "sensors.torque_sigma")
    delay = _int(tab, "delay_samples", "sensors.delay_samples", 0)
    if delay < 0:
        _err("sensors.delay_samples", f"must be >= 0, got {delay}")
    return Sensors(counts, sigma, delay, _int(tab, "seed", "sensors.seed", 0))


def _load(doc: dict, meta: dict) -> Load | None:
    tab = _table(doc, "load", "load", required=False)
    if tab is None:
        return None
    _no_unknown(tab, ("force", "period", "start", "stop", "ramp"), "load")
    output = meta.get("output")
    if not output:
        _err("load", f"mechanism {meta.get('prefix')!r} declares no output point to load")
    force = _vector(tab, "force", "load.force", 2)
    period = _float(tab, "period", "load.period", 0.0)
    start, stop = _float(tab, "start", "load.start"), _float(tab, "stop", "load.stop")
    ramp = _float(tab, "ramp", "load.ramp")
    if period < 0:
        _err("load.period", f"must be >= 0 (0: not periodic), got {period}")
    if not stop > start:
        _err("load.stop", f"must be after load.start = {start}, got {stop}")
    if period > 0 and stop > period:
        _err("load.stop", f"must be within one period ({period} s), got {stop}")
    if not (ramp > 0 and 2 * ramp <= stop - start):
        _err("load.ramp", f"must be > 0 and at most half the window ({(stop - start) / 2:g} s), got {ramp}")
    return Load(output["point"], (force[0], force[1]), period, start, stop, ramp)


def load_scenario(path: str | Path, model_overrides: dict[str, str | Path] | None = None, *,
                  meta: dict | None = None) -> Scenario:
    """Read and validate a scenario TOML file (see the module docstring).

    ``model_overrides`` maps keys of ``[models]`` (e.g. ``plant``,
    ``estimated``) to parameter files that replace the scenario's own: the
    same experiment on another machine or with another estimate.  Relative
    override paths resolve against the current directory.
    """
    from hmgen.runtime.textfile import read_toml

    path = Path(path)
    doc = read_toml(path, "scenario", InvalidScenarioError)
    for key, file in (model_overrides or {}).items():
        models = doc.get("models")
        if not isinstance(models, dict) or key not in models:
            known = ", ".join(models) if isinstance(models, dict) else "none"
            raise InvalidScenarioError(f"{path}: override models.{key}: not a key of [models] (known: {known})")
        models[key] = str(Path(file).resolve())
    try:
        return parse_scenario(doc, path.parent, str(path), meta=meta, overridden=(model_overrides or {}).keys())
    except InvalidScenarioError as exc:
        raise InvalidScenarioError(f"{path}: {exc}") from None
