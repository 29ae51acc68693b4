"""The task spec of a machine co-design (TOML), validated once on load.

A spec states what the process needs and leaves the rest free: the output
coordinate's top and bottom positions (each within a tolerance), a dwell (a
window of cycle angle where the output stays within a band about the
bottom), the cycle rate, the process load (a scenario's ``[load]`` table)
and optional key points ``y(angle) = value +- tolerance``.  Outside those
the output's law is free.  The cycle angle ``theta`` runs 0 .. 2 pi over one
cycle (``t = theta / rate``); for the hybrid machine it is the CV crank's
angle past its phase.  ``design/specs/sevenbar_press.toml`` documents every
key; every error names the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from hmgen.runtime.textfile import finite_number

from .errors import SpecError

AXES = {"x": 0, "y": 1}
OBJECTIVES = ("peak", "rms", "energy", "weighted")
TOP_KEYS = ("mechanism", "params", "mode", "cv_joint", "start", "task", "load", "variables", "constraints",
            "objective", "pareto", "solver", "direct", "cv_motor", "closed_loop")


@dataclass(frozen=True)
class Counterweight:
    link: str
    mass: tuple          # (lo, hi) kg
    position: tuple      # (lo, hi) m, signed along the link from its proximal joint
    radius: float = 0.0  # m, a disc's radius (its own inertia m r^2 / 2)


@dataclass(frozen=True)
class KeyPoint:
    angle: float      # rad of cycle angle
    value: float      # m
    tolerance: float  # m


@dataclass(frozen=True)
class Ratio:
    num: str
    den: str
    lo: float
    hi: float


@dataclass(frozen=True)
class Spec:
    path: Path
    mechanism: str
    params: Path
    mode: int
    cv_joint: int                 # 0-based
    start: dict                   # parameter name -> value replacing the params file's
    servo_start: Path | None      # scenario whose servo trajectory starts the HM
    axis: int
    rate: float                   # rad/s (cycle rate; the CV speed)
    top: float
    top_tol: float
    bottom: float
    bottom_tol: float
    dwell: tuple
    dwell_band: float
    process_work: float           # J per cycle the load must absorb (0: no requirement)
    key_points: tuple
    load: dict | None             # force, period, start, stop, ramp (a scenario's [load])
    geometry: dict                # name -> (lo, hi)
    counterweights: tuple
    flywheel: tuple | None        # (lo, hi) kg m^2, or None: no flywheel variable
    harmonics: int
    amplitude: float              # rad, bound on each Fourier coefficient
    cv_phase: tuple | None        # (lo, hi) or None (fixed at 0)
    scale_bars: bool
    singularity: float
    transmission: float           # rad, minimum transmission angle of every dyad
    transmission_node_margin: float  # rad added at the optimiser's nodes (the dense check asks the bound itself)
    torque_limit: float           # N m, each motor
    speed_limit: float            # rad/s
    cv_ripple: float
    ripple_safety: float
    margin: float                 # m of every output tolerance kept for the closed loop
    ratios: tuple
    objective: str
    weights: dict
    energy_bound: float           # servo energy <= this x the optimised direct drive's (0: no bound)
    select: str                   # "bound": the energy_bound optimum; "c_loop": the front's point with most C-loop margin
    pareto_points: int
    pareto_fractions: tuple       # the front's energy bounds, fractions of the direct drive's energy
    nodes: int
    check_factor: int
    starts: int
    seed: int
    max_iter: int
    spread: float
    history: int                  # L-BFGS memory (IPOPT limited_memory_max_history)
    workers: int                  # processes the starts run in
    direct_crank: str             # "rotate" or "swing"
    direct_harmonics: int
    direct_servo: tuple           # (lo, hi) rad: the locked servo crank's angle
    direct_servo_start: float
    cv_motor: dict
    closed_loop: dict
    extra: dict = field(default_factory=dict)

    @property
    def period(self) -> float:
        return 2 * math.pi / self.rate


def _num(tab, key, where, default=None, positive=False, nonneg=False):
    v = finite_number(tab, key, f"{where} {key}", SpecError, default)
    if positive and not v > 0:
        raise SpecError(f"{where} {key} must be > 0, got {v}")
    if nonneg and not v >= 0:
        raise SpecError(f"{where} {key} must be >= 0, got {v}")
    return v


def _int(tab, key, where, default, lo=None):
    v = tab.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or (lo is not None and v < lo):
        raise SpecError(f"{where} {key} must be an integer{'' if lo is None else f' >= {lo}'}, got {v!r}")
    return v


def _bounds(v, where):
    if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                        and math.isfinite(x) for x in v) and v[0] <= v[1]):
        raise SpecError(f"{where} must be [lo, hi] with lo <= hi, got {v!r}")
    return (float(v[0]), float(v[1]))


def _table(doc, key, where, required=True):
    v = doc.get(key)
    if v is None:
        if required:
            raise SpecError(f"{where}: [{key}] is missing")
        return {}
    if not isinstance(v, dict):
        raise SpecError(f"{where}: [{key}] must be a table")
    return v


def _unknown(tab, known, where):
    for k in tab:
        if k not in known:
            raise SpecError(f"{where} {k}: unknown key (expected one of {', '.join(known)})")


def _choice(tab, key, options, default, where):
    v = tab.get(key, default)
    if v not in options:
        raise SpecError(f"{where} {key} must be one of {', '.join(options)}, got {v!r}")
    return v


def _fractions(tab, where):
    v = tab.get("energy_fractions", [])
    if not (isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0
                                        for x in v)):
        raise SpecError(f"{where} energy_fractions must be a list of numbers > 0, got {v!r}")
    return tuple(sorted(float(x) for x in v))


def load_spec(path) -> Spec:
    """Read and validate a spec; raises SpecError naming the file and key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SpecError(f"{path}: no such file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not TOML ({exc})") from None
    where = f"{path}:"
    _unknown(doc, TOP_KEYS, where)
    mech = doc.get("mechanism")
    if not isinstance(mech, str):
        raise SpecError(f"{path}: mechanism (a string) is missing")
    if not isinstance(doc.get("params"), str):
        raise SpecError(f"{path}: params (a path) is missing")
    params = (path.parent / doc["params"]).resolve()
    if not params.is_file():
        raise SpecError(f"{path}: params: no such file {params}")
    start = dict(_table(doc, "start", where, required=False))
    servo_start = start.pop("servo", None)
    if servo_start is not None:
        servo_start = (path.parent / servo_start).resolve()
        if not servo_start.is_file():
            raise SpecError(f"{path}: [start] servo: no such file {servo_start}")
    for k, v in start.items():
        _num(start, k, f"{where} [start]")

    task = _table(doc, "task", where)
    w = f"{where} [task]"
    _unknown(task, ("axis", "rate", "top", "top_tolerance", "bottom", "bottom_tolerance", "dwell", "dwell_band",
                    "key_point", "process_work"), w)
    axis = task.get("axis", "y")
    if axis not in AXES:
        raise SpecError(f"{w} axis must be one of {', '.join(AXES)}, got {axis!r}")
    dwell = _bounds(task.get("dwell"), f"{w} dwell")
    if not 0 <= dwell[0] < dwell[1] <= 2 * math.pi:
        raise SpecError(f"{w} dwell must lie in [0, 2 pi] with start < stop, got {list(dwell)}")
    kps = []
    for i, kp in enumerate(task.get("key_point", [])):
        kw = f"{w} key_point[{i}]"
        kps.append(KeyPoint(_num(kp, "angle", kw), _num(kp, "value", kw), _num(kp, "tolerance", kw, positive=True)))

    load = doc.get("load")
    if load is not None:
        lw = f"{where} [load]"
        _unknown(load, ("force", "period", "start", "stop", "ramp"), lw)
        f = load.get("force")
        if not (isinstance(f, list) and len(f) == 2):
            raise SpecError(f"{lw} force must be [Fx, Fy] in N")
        load = {"force": [float(x) for x in f], "period": _num(load, "period", lw, 0.0, nonneg=True),
                "start": _num(load, "start", lw), "stop": _num(load, "stop", lw),
                "ramp": _num(load, "ramp", lw, positive=True)}
        if not (load["stop"] > load["start"] and 2 * load["ramp"] <= load["stop"] - load["start"]):
            raise SpecError(f"{lw} needs stop > start and 2 ramp <= stop - start")

    var = _table(doc, "variables", where)
    vw = f"{where} [variables]"
    _unknown(var, ("geometry", "counterweights", "flywheel", "harmonics", "amplitude", "cv_phase",
                   "scale_bars"), vw)
    geometry = {k: _bounds(v, f"{vw} geometry.{k}") for k, v in var.get("geometry", {}).items()}
    cws = []
    for link, tab in var.get("counterweights", {}).items():
        cw = f"{vw} counterweights.{link}"
        _unknown(tab, ("mass", "position", "radius"), cw)
        cws.append(Counterweight(link, _bounds(tab.get("mass"), f"{cw}.mass"),
                                 _bounds(tab.get("position"), f"{cw}.position"),
                                 _num(tab, "radius", cw, 0.0, nonneg=True)))
        if cws[-1].mass[0] < 0:
            raise SpecError(f"{cw}.mass must be >= 0 kg")
    fly = var.get("flywheel", False)
    flywheel = None if fly is False else _bounds(fly, f"{vw} flywheel")
    phase = var.get("cv_phase", False)
    cv_phase = None if phase is False else _bounds(phase, f"{vw} cv_phase")

    con = _table(doc, "constraints", where)
    cw_ = f"{where} [constraints]"
    _unknown(con, ("singularity", "transmission_deg", "servo_torque", "servo_speed", "cv_ripple", "ripple_safety",
                   "margin", "ratio", "transmission_node_margin_deg"), cw_)
    ratios = tuple(Ratio(r["num"], r["den"], *_bounds([r.get("min"), r.get("max")], f"{cw_} ratio[{i}]"))
                   for i, r in enumerate(con.get("ratio", [])))
    for r in ratios:
        for n in (r.num, r.den):
            if n not in geometry:
                raise SpecError(f"{cw_} ratio: {n} is not a free geometry variable")

    obj = _table(doc, "objective", where, required=False)
    kind = obj.get("kind", "peak")
    if kind not in OBJECTIVES:
        raise SpecError(f"{where} [objective] kind must be one of {', '.join(OBJECTIVES)}, got {kind!r}")
    weights = {k: _num(obj.get("weights", {}), k, f"{where} [objective] weights", 0.0, nonneg=True)
               for k in ("peak", "rms", "energy")}
    if kind == "weighted" and not any(weights.values()):
        raise SpecError(f"{where} [objective] weights: a weighted objective needs a weight > 0")
    sol = _table(doc, "solver", where, required=False)
    sw = f"{where} [solver]"
    direct = _table(doc, "direct", where, required=False)
    dw = f"{where} [direct]"
    crank = direct.get("crank", "rotate")
    if crank not in ("rotate", "swing"):
        raise SpecError(f"{dw} crank must be 'rotate' or 'swing', got {crank!r}")
    cvm = _table(doc, "cv_motor", where, required=False)
    cl = _table(doc, "closed_loop", where, required=False)
    clw = f"{where} [closed_loop]"
    spec = Spec(
        path=path.resolve(), mechanism=mech, params=params, mode=_int(doc, "mode", where, 1),
        cv_joint=_int(doc, "cv_joint", where, 1, lo=1) - 1, start=start, servo_start=servo_start,
        axis=AXES[axis], rate=_num(task, "rate", w, positive=True),
        top=_num(task, "top", w), top_tol=_num(task, "top_tolerance", w, positive=True),
        bottom=_num(task, "bottom", w), bottom_tol=_num(task, "bottom_tolerance", w, positive=True),
        dwell=dwell, dwell_band=_num(task, "dwell_band", w, positive=True),
        process_work=_num(task, "process_work", w, 0.0, nonneg=True), key_points=tuple(kps), load=load,
        geometry=geometry, counterweights=tuple(cws), flywheel=flywheel,
        harmonics=_int(var, "harmonics", vw, 8, lo=1), amplitude=_num(var, "amplitude", vw, 1.0, positive=True),
        cv_phase=cv_phase, scale_bars=bool(var.get("scale_bars", True)),
        singularity=_num(con, "singularity", cw_, 0.1, nonneg=True),
        transmission=math.radians(_num(con, "transmission_deg", cw_, 30.0, nonneg=True)),
        transmission_node_margin=math.radians(_num(con, "transmission_node_margin_deg", cw_, 0.0, nonneg=True)),
        torque_limit=_num(con, "servo_torque", cw_, positive=True),
        speed_limit=_num(con, "servo_speed", cw_, positive=True),
        cv_ripple=_num(con, "cv_ripple", cw_, 0.05, positive=True),
        ripple_safety=_num(con, "ripple_safety", cw_, 0.8, positive=True),
        margin=_num(con, "margin", cw_, 0.0, nonneg=True), ratios=ratios,
        objective=kind, weights=weights, energy_bound=_num(obj, "energy_bound", f"{where} [objective]", 0.0,
                                                           nonneg=True),
        select=_choice(obj, "select", ("bound", "c_loop"), "bound", f"{where} [objective]"),
        pareto_points=_int(doc.get("pareto", {}), "points", f"{where} [pareto]", 0, lo=0),
        pareto_fractions=_fractions(doc.get("pareto", {}), f"{where} [pareto]"),
        nodes=_int(sol, "nodes", sw, 64, lo=8), check_factor=_int(sol, "check_factor", sw, 4, lo=4),
        starts=_int(sol, "starts", sw, 4, lo=1), seed=_int(sol, "seed", sw, 1),
        max_iter=_int(sol, "max_iter", sw, 400, lo=1), spread=_num(sol, "spread", sw, 0.1, nonneg=True),
        history=_int(sol, "lbfgs_history", sw, 30, lo=1), workers=_int(sol, "workers", sw, 2, lo=1),
        direct_crank=crank, direct_harmonics=_int(direct, "harmonics", dw, 8, lo=0),
        direct_servo=_bounds(direct.get("servo_angle", [-math.pi, math.pi]), f"{dw} servo_angle"),
        direct_servo_start=_num(direct, "servo_angle_start", dw, 0.0),
        cv_motor={"k": _num(cvm, "k", f"{where} [cv_motor]", 2.0, positive=True),
                  "tau_breakdown": _num(cvm, "tau_breakdown", f"{where} [cv_motor]", 0.0, nonneg=True)},
        closed_loop={"P": float(_num(cl, "P", clw, 40.0, positive=True)),
                     "Ks": _num(cl, "Ks", clw, 1.0, positive=True), "phi": _num(cl, "phi", clw, 0.5, positive=True),
                     "dt": _num(cl, "dt", clw, 1e-4, positive=True), "cycles": _int(cl, "cycles", clw, 5, lo=5),
                     "model_error": _num(cl, "model_error", clw, 0.0)},
    )
    band = min(spec.top_tol, spec.bottom_tol, spec.dwell_band, *(k.tolerance for k in spec.key_points))
    if spec.margin >= band:
        raise SpecError(f"{cw_} margin ({spec.margin:g} m) must be below every output tolerance ({band:g} m)")
    if spec.top <= spec.bottom:
        raise SpecError(f"{w} top must be above bottom")
    return spec
