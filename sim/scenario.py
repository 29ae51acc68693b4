"""Scenario files: what to simulate, validated once on load.

A scenario (see ``sim/scenarios/paper.toml`` for a commented example) holds

``[simulation]``  horizon [s], dt [s] (control period), substeps, mode,
                  output_every (decimation of the saved trajectories);
``[models]``      named parameter files (paths relative to the scenario);
                  ``plant`` is the simulated machine, the others are models
                  a controller may use;
``[trajectory.q1]``, ``[trajectory.q2]``  offset [rad], rate [rad/s] and
                  sine terms amplitude [rad], omega [rad/s], phase [rad];
``[initial]``     q_offset [rad], dq_offset [rad/s] from the desired start;
``[controller.computed_torque]``  Kp [1/s^2], Kv [1/s];
``[controller.sliding_mode]``     P [1/s], Ks [N m], phi [rad/s];
``[[case]]``      name, controller, model, control, boundary_layer;
``[study]``       optional: model and phi_sweep [rad/s], sampled sliding mode
                  re-run at each boundary layer (0 = sgn) for the report.

Every rule broken raises :class:`InvalidScenarioError` naming the key
(``simulation.dt``, ``case[2].controller``, ...).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InvalidScenarioError
from .params import load_params

CONTROLLERS = ("computed_torque", "sliding_mode")
CONTROL_MODES = ("sampled", "continuous")
MAX_SINES = 8  # HMSIM_MAX_SINES in sim/csrc/hmsim.h
NQ = 2


@dataclass(frozen=True)
class Trajectory:
    """Desired joints ``q_i(t) = offset_i + rate_i t + sum_k A_ik sin(w_ik t + ph_ik)``."""

    offset: tuple[float, float]              # rad
    rate: tuple[float, float]                # rad/s
    amplitude: tuple[tuple[float, ...], ...]  # rad, per joint
    omega: tuple[tuple[float, ...], ...]      # rad/s, per joint
    phase: tuple[tuple[float, ...], ...]      # rad, per joint

    def evaluate(self, t):
        """Return ``(q, dq, ddq)``, each of shape ``t.shape + (2,)`` [rad, rad/s, rad/s^2]."""
        t = np.asarray(t, dtype=np.float64)
        q = np.empty(t.shape + (NQ,))
        dq = np.empty_like(q)
        ddq = np.empty_like(q)
        for i in range(NQ):
            a = self.offset[i] + self.rate[i] * t
            da = np.full_like(t, self.rate[i])
            dda = np.zeros_like(t)
            for A, w, ph in zip(self.amplitude[i], self.omega[i], self.phase[i]):
                s, c = np.sin(w * t + ph), np.cos(w * t + ph)
                a = a + A * s
                da = da + A * w * c
                dda = dda - A * w * w * s
            q[..., i], dq[..., i], ddq[..., i] = a, da, dda
        return q, dq, ddq


@dataclass(frozen=True, eq=False)
class Case:
    name: str
    controller: str          # one of CONTROLLERS
    model: str               # key of [models]
    model_path: Path
    p_model: np.ndarray      # (18,)
    control: str             # one of CONTROL_MODES
    boundary_layer: bool     # sliding mode: sat(s/phi) instead of sgn(s)
    gains: dict              # Kp, Kv or P, Ks, phi (phi = 0 when boundary_layer is false)


@dataclass(frozen=True, eq=False)
class Scenario:
    source: str
    horizon: float           # s
    dt: float                # s, control period
    substeps: int            # RK4 steps per period
    nsteps: int              # control periods in the horizon
    mode: int                # +1 / -1
    output_every: int        # decimation of trajectories.npz
    plant_path: Path
    p_plant: np.ndarray      # (18,)
    trajectory: Trajectory
    q_offset: tuple[float, float]
    dq_offset: tuple[float, float]
    cases: tuple[Case, ...]
    phi_sweep: tuple[Case, ...] = ()  # [study]: sampled sliding mode at several boundary layers

    def initial_state(self) -> np.ndarray:
        """``[q1, q2, dq1, dq2]`` at t = 0 [rad, rad/s]."""
        q, dq, _ = self.trajectory.evaluate(0.0)
        return np.concatenate([q + np.array(self.q_offset), dq + np.array(self.dq_offset)])

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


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
    x = float(v)
    if not math.isfinite(x):
        _err(name, f"non-finite value {v!r}")
    return x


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


def _vector(tab: dict, key: str, name: str, length: int | None = NQ, default=None) -> tuple[float, ...]:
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
        if not math.isfinite(float(x)):
            _err(f"{name}[{j}]", f"non-finite value {x!r}")
        out.append(float(x))
    return tuple(out)


def _gains(vec: tuple[float, ...], name: str) -> tuple[float, ...]:
    for j, x in enumerate(vec):
        if x < 0.0:
            _err(f"{name}[{j}]", f"negative gain {x!r} (gains must be >= 0)")
    return vec


# --------------------------------------------------------------------- parse
def parse_scenario(doc: dict, base_dir: str | Path = ".", source: str = "<scenario>") -> Scenario:
    """Validate a parsed scenario document; paths resolve against ``base_dir``."""
    base_dir = Path(base_dir)
    _no_unknown(doc, ("simulation", "models", "trajectory", "initial", "controller", "case", "study"), "")

    sim = _table(doc, "simulation", "simulation")
    _no_unknown(sim, ("horizon", "dt", "substeps", "mode", "output_every"), "simulation")
    horizon = _float(sim, "horizon", "simulation.horizon")
    if horizon <= 0.0:
        _err("simulation.horizon", f"must be > 0 s, got {horizon!r}")
    dt = _float(sim, "dt", "simulation.dt")
    if dt <= 0.0:
        _err("simulation.dt", f"must be > 0 s, got {dt!r}")
    nsteps = int(round(horizon / dt))
    if nsteps < 1 or abs(nsteps * dt - horizon) > 1e-9 * horizon:
        _err("simulation.horizon", f"must be a whole number (>= 1) of dt = {dt!r} s, got {horizon!r} s")
    substeps = _int(sim, "substeps", "simulation.substeps", 1)
    if substeps < 1:
        _err("simulation.substeps", f"must be >= 1, got {substeps}")
    mode = _int(sim, "mode", "simulation.mode", 1)
    if mode not in (1, -1):
        _err("simulation.mode", f"must be +1 or -1, got {mode}")
    output_every = _int(sim, "output_every", "simulation.output_every", 1)
    if output_every < 1:
        _err("simulation.output_every", f"must be >= 1, got {output_every}")

    models = _table(doc, "models", "models")
    if "plant" not in models:
        _err("models.plant", "missing")
    model_paths: dict[str, Path] = {}
    model_p: dict[str, np.ndarray] = {}
    for k in models:
        rel = _str(models, k, f"models.{k}")
        path = (base_dir / rel).resolve() if not Path(rel).is_absolute() else Path(rel)
        model_paths[k] = path
        model_p[k] = load_params(path)  # InvalidParametersError names the file and field

    tr = _table(doc, "trajectory", "trajectory")
    _no_unknown(tr, ("q1", "q2"), "trajectory")
    offs, rates, amps, oms, phs = [], [], [], [], []
    for i in (1, 2):
        pre = f"trajectory.q{i}"
        t = _table(tr, f"q{i}", pre)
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
    traj = Trajectory(tuple(offs), tuple(rates), tuple(amps), tuple(oms), tuple(phs))

    ini = _table(doc, "initial", "initial", required=False) or {}
    _no_unknown(ini, ("q_offset", "dq_offset"), "initial")
    q_off = _vector(ini, "q_offset", "initial.q_offset", NQ, (0.0, 0.0))
    dq_off = _vector(ini, "dq_offset", "initial.dq_offset", NQ, (0.0, 0.0))

    ctrl = _table(doc, "controller", "controller", required=False) or {}
    _no_unknown(ctrl, CONTROLLERS, "controller")
    gains: dict[str, dict] = {}
    if "computed_torque" in ctrl:
        g = _table(ctrl, "computed_torque", "controller.computed_torque")
        _no_unknown(g, ("Kp", "Kv"), "controller.computed_torque")
        gains["computed_torque"] = {
            "Kp": _gains(_vector(g, "Kp", "controller.computed_torque.Kp"), "controller.computed_torque.Kp"),
            "Kv": _gains(_vector(g, "Kv", "controller.computed_torque.Kv"), "controller.computed_torque.Kv"),
        }
    if "sliding_mode" in ctrl:
        g = _table(ctrl, "sliding_mode", "controller.sliding_mode")
        _no_unknown(g, ("P", "Ks", "phi"), "controller.sliding_mode")
        phi = _float(g, "phi", "controller.sliding_mode.phi", 0.0)
        if phi < 0.0:
            _err("controller.sliding_mode.phi", f"negative gain {phi!r} (boundary layer must be >= 0 rad/s)")
        gains["sliding_mode"] = {
            "P": _gains(_vector(g, "P", "controller.sliding_mode.P"), "controller.sliding_mode.P"),
            "Ks": _gains(_vector(g, "Ks", "controller.sliding_mode.Ks"), "controller.sliding_mode.Ks"),
            "phi": phi,
        }

    raw_cases = doc.get("case")
    if raw_cases is None:
        _err("case", "missing (at least one [[case]])")
    if not isinstance(raw_cases, list) or not raw_cases or not all(isinstance(c, dict) for c in raw_cases):
        _err("case", "wrong type: must be an array of tables [[case]]")
    cases: list[Case] = []
    for j, c in enumerate(raw_cases):
        pre = f"case[{j}]"
        _no_unknown(c, ("name", "controller", "model", "control", "boundary_layer"), pre)
        name = _str(c, "name", f"{pre}.name")
        if not re.fullmatch(r"[A-Za-z0-9_]+", name):
            _err(f"{pre}.name", f"must match [A-Za-z0-9_]+, got {name!r}")
        if any(x.name == name for x in cases):
            _err(f"{pre}.name", f"duplicate case name {name!r}")
        controller = _str(c, "controller", f"{pre}.controller")
        if controller not in CONTROLLERS:
            _err(f"{pre}.controller", f"unknown controller {controller!r} (expected one of {', '.join(CONTROLLERS)})")
        if controller not in gains:
            _err(f"controller.{controller}", f"missing (gains for {pre}, controller {controller!r})")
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
        g = dict(gains[controller])
        if controller == "sliding_mode":
            if bl and not g["phi"] > 0.0:
                _err("controller.sliding_mode.phi", f"must be > 0 rad/s for {pre} (boundary_layer = true)")
            if not bl:
                g["phi"] = 0.0
        cases.append(Case(name, controller, model, model_paths[model], model_p[model], control, bl, g))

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
                 dict(gains["sliding_mode"], phi=phi))
            for j, phi in enumerate(phis))

    return Scenario(source, horizon, dt, substeps, nsteps, mode, output_every, model_paths["plant"],
                    model_p["plant"], traj, q_off, dq_off, tuple(cases), sweep)


def load_scenario(path: str | Path, model_overrides: dict[str, str | Path] | None = None) -> Scenario:
    """Read and validate a scenario TOML file (see the module docstring).

    ``model_overrides`` maps keys of ``[models]`` (e.g. ``plant``,
    ``estimated``) to parameter files that replace the scenario's own: the
    same experiment on another machine or with another estimate.
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise InvalidScenarioError(f"{path}: cannot read scenario: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidScenarioError(f"{path}: not valid TOML: {exc}") from exc
    for key, file in (model_overrides or {}).items():
        models = doc.get("models")
        if not isinstance(models, dict) or key not in models:
            known = ", ".join(models) if isinstance(models, dict) else "none"
            raise InvalidScenarioError(f"{path}: override models.{key}: not a key of [models] (known: {known})")
        models[key] = str(Path(file).resolve())
    try:
        return parse_scenario(doc, path.parent, str(path))
    except InvalidScenarioError as exc:
        raise InvalidScenarioError(f"{path}: {exc}") from None
