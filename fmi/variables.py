"""The variables of a plant or controller FMU, decided from meta.json alone.

Every name, size, unit and order comes from the mechanism's meta (its
``q_ind``, ``q_dep``, ``coordinates``, ``parameters``, ``theta``,
``output`` and the argument records of its functions); this module only
lays them out as FMI scalar variables with value references, causality,
variability and start values.  The templates print the layout; the C core
reads the same layout from the rendered ``hmfmu_config.h``.

Value references: every Float64 variable first (0 .. nreal - 1, which is
also its slot in the C core's ``r[]``), then the Int32 ones, then (FMI 3
only) the independent variable ``time``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import FmuError

# The generalised force that does work on a coordinate of this unit.
_FORCE_UNIT = {"rad": "N m", "m": "N"}

LAWS = ("computed_torque", "sliding_mode", "adaptive")


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str                 # "real" (Float64) or "int" (Int32)
    causality: str            # parameter, input, output, local
    variability: str          # fixed, continuous, discrete
    initial: str | None       # exact, calculated (None: FMI's default for the combination)
    start: float | int | None
    unit: str | None
    description: str
    kind: str                 # the C core's slot kind: PARAMETER, STATE, INPUT, OUTPUT, DERIVATIVE
    derivative_of: str | None = None  # name of the state this is the derivative of

    @property
    def start_text(self) -> str:
        """The start value as XML prints it (repr: the shortest text that reads back to the same double)."""
        if self.start is None:
            return ""
        return str(int(self.start)) if self.type == "int" else repr(float(self.start))


@dataclass(frozen=True)
class Layout:
    """One FMU's variables and the C blocks they form."""

    role: str                         # "plant" or "controller"
    law: str | None                   # the controller's law
    variables: tuple[Variable, ...]
    blocks: dict[str, int]            # C macro HMFMU_VR_<key> -> first value reference of the block
    int_slots: dict[str, int]         # C macro HMFMU_IV_<key> -> index among the Int32 variables
    states: tuple[str, ...] = ()      # continuous states, in order
    derivatives: tuple[str, ...] = ()  # their derivatives, same order
    macros: dict[str, int] = field(default_factory=dict)  # further HMFMU_<key> integers for the core

    @property
    def reals(self) -> list[Variable]:
        return [v for v in self.variables if v.type == "real"]

    @property
    def ints(self) -> list[Variable]:
        return [v for v in self.variables if v.type == "int"]

    def by_name(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def units(self) -> list[str]:
        return [v.unit for v in self.variables if v.unit]


class _Builder:
    def __init__(self):
        self.reals: list[dict] = []
        self.ints: list[dict] = []
        self.blocks: dict[str, int] = {}
        self.int_slots: dict[str, int] = {}

    def block(self, key: str) -> None:
        self.blocks[key] = len(self.reals)

    def real(self, name, causality, variability, initial, start, unit, description, kind, derivative_of=None):
        if start is not None and not math.isfinite(float(start)):
            raise FmuError(f"start value of {name} is not finite: {start!r}")
        self.reals.append(dict(name=name, type="real", causality=causality, variability=variability,
                               initial=initial, start=None if start is None else float(start), unit=unit,
                               description=description, kind=kind, derivative_of=derivative_of))

    def integer(self, key, name, start, description):
        self.int_slots[key] = len(self.ints)
        self.ints.append(dict(name=name, type="int", causality="parameter", variability="fixed", initial="exact",
                              start=int(start), unit=None, description=description, kind="PARAMETER"))

    def parameters(self, meta: dict, p, what: str) -> None:
        self.block("P")
        for spec, value in zip(meta["parameters"], p):
            self.real(spec["name"], "parameter", "fixed", "exact", value, spec["unit"],
                      f"{what}{spec['description']}", "PARAMETER")

    def mode(self, meta: dict, mode: int) -> None:
        values = meta["modes"]["values"]
        if int(mode) not in values:
            raise FmuError(f"mode {mode!r} is not an assembly mode of {meta['prefix']} "
                           f"({meta['modes']['encoding']}: {values})")
        self.integer("MODE", "mode", mode, f"assembly mode ({meta['modes']['encoding']}, one of {values}); "
                                           f"see the generated header's notes")

    def layout(self, role, law=None, states=(), derivatives=(), macros=None) -> Layout:
        records = self.reals + self.ints
        names = [r["name"] for r in records]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise FmuError(f"variable names clash: {', '.join(dup)}")
        variables = tuple(Variable(vr=i, **r) for i, r in enumerate(records))
        return Layout(role=role, law=law, variables=variables, blocks=dict(self.blocks),
                      int_slots=dict(self.int_slots), states=tuple(states), derivatives=tuple(derivatives),
                      macros=dict(macros or {}))


def coordinates(meta: dict) -> dict[str, dict]:
    return {c["name"]: c for c in meta["coordinates"]}


def force_unit(coordinate: dict) -> str:
    try:
        return _FORCE_UNIT[coordinate["unit"]]
    except KeyError:
        raise FmuError(f"coordinate {coordinate['name']}: no generalised force unit for unit "
                       f"{coordinate['unit']!r}") from None


def plant_layout(meta: dict, p, q0, dq0, mode: int, step: float) -> Layout:
    """The plant FMU: states q, dq; inputs tau and the output point's force."""
    coord = coordinates(meta)
    q_ind, q_dep = list(meta["q_ind"]), list(meta["q_dep"])
    nq = len(q_ind)
    if len(q0) != nq or len(dq0) != nq:
        raise FmuError(f"start state needs {nq} angles and {nq} rates ({', '.join(q_ind)}), "
                       f"got {len(q0)} and {len(dq0)}")
    if "output" not in meta or "point" not in meta.get("output", {}):
        raise FmuError(f"{meta['prefix']} has no output point in its meta; the plant FMU needs one")
    point = meta["output"]["point"]
    b = _Builder()
    b.block("Q")
    for n, v in zip(q_ind, q0):
        b.real(n, "output", "continuous", "exact", v, coord[n]["unit"], f"independent coordinate {n} (state)", "STATE")
    b.block("DQ")
    for n, v in zip(q_ind, dq0):
        b.real(f"{n}_dot", "output", "continuous", "exact", v, f"{coord[n]['unit']}/s", f"rate of {n} (state)",
               "STATE")
    b.block("DER_Q")
    for n in q_ind:
        b.real(f"der({n})", "local", "continuous", "calculated", None, f"{coord[n]['unit']}/s",
               f"derivative of {n}", "DERIVATIVE", derivative_of=n)
    b.block("DER_DQ")
    for n in q_ind:
        b.real(f"der({n}_dot)", "local", "continuous", "calculated", None, f"{coord[n]['unit']}/s^2",
               f"derivative of {n}_dot (forward dynamics)", "DERIVATIVE", derivative_of=f"{n}_dot")
    b.block("TAU")
    for n in q_ind:
        b.real(f"tau_{n}", "input", "continuous", None, 0.0, force_unit(coord[n]),
               f"actuator {'torque' if coord[n]['unit'] == 'rad' else 'force'} on {n}", "INPUT")
    b.block("FORCE")
    for axis in ("x", "y"):
        b.real(f"F_{point}_{axis}", "input", "continuous", None, 0.0, "N",
               f"external force on the output point {point}, {axis} component", "INPUT")
    b.block("QDEP")
    for n in q_dep:
        b.real(n, "output", "continuous", "calculated", None, coord[n]["unit"], f"dependent coordinate {n}", "OUTPUT")
    b.block("POINT")
    for suffix, unit, what in (("x", "m", "x of"), ("y", "m", "y of"), ("vx", "m/s", "x velocity of"),
                               ("vy", "m/s", "y velocity of")):
        b.real(f"{point}_{suffix}", "output", "continuous", "calculated", None, unit,
               f"{what} the output point {point}", "OUTPUT")
    b.block("ENERGY")
    b.real("kinetic_energy", "output", "continuous", "calculated", None, "J", "kinetic energy", "OUTPUT")
    b.real("potential_energy", "output", "continuous", "calculated", None, "J", "potential energy (gravity)", "OUTPUT")
    b.block("MEASURE")
    b.real("singularity_measure", "output", "continuous", "calculated", None, None,
           f"|det| of the dependent-coordinate Jacobian over its column norms; the library refuses states below "
           f"{meta['singularity_tol']!r}", "OUTPUT")
    b.parameters(meta, p, "")
    b.block("STEP")
    if not (step > 0):
        raise FmuError(f"internal step {step!r} must be positive")
    b.real("rk4_step", "parameter", "fixed", "exact", step, "s",
           "Co-Simulation: longest internal RK4 step (each communication step is split into equal steps no longer)",
           "PARAMETER")
    b.mode(meta, mode)
    states = q_ind + [f"{n}_dot" for n in q_ind]
    return b.layout("plant", states=states, derivatives=[f"der({s})" for s in states])


def law_function(meta: dict, law: str) -> dict:
    for f in meta["functions"]:
        if f["name"] == f"{meta['prefix']}_{law}":
            return f
    raise FmuError(f"{meta['prefix']} exports no {law} law")


def controller_layout(meta: dict, law: str, p, mode: int, gains: dict, theta_hat0=None) -> Layout:
    """The controller FMU: the law's gains (its meta arguments of role gain/phi) as parameters."""
    if law not in LAWS:
        raise FmuError(f"unknown controller {law!r}; known: {', '.join(LAWS)}")
    coord = coordinates(meta)
    q_ind = list(meta["q_ind"])
    nq = len(q_ind)
    theta = [t["name"] for t in meta["theta"]]
    fn = law_function(meta, law)
    b = _Builder()
    for key, suffix, per, what in (("Q", "", "", "measured"), ("DQ", "_dot", "/s", "measured rate of"),
                                   ("QD", "_des", "", "desired"), ("DQD", "_dot_des", "/s", "desired rate of"),
                                   ("DDQD", "_ddot_des", "/s^2", "desired acceleration of")):
        b.block(key)
        for n in q_ind:
            b.real(f"{n}{suffix}", "input", "continuous", None, 0.0, f"{coord[n]['unit']}{per}", f"{what} {n}",
                   "INPUT")
    b.block("TAU")
    for n in q_ind:
        b.real(f"tau_{n}", "output", "discrete", "calculated", None, force_unit(coord[n]),
               f"torque on {n}: the law at the current inputs, held over the step", "OUTPUT")
    if law == "adaptive":
        b.block("THETA")
        for t in theta:
            b.real(f"theta_hat_{t}", "output", "discrete", "calculated", None, None,
                   f"current estimate of base parameter {t}", "OUTPUT")
    b.parameters(meta, p, "controller's model: ")
    b.mode(meta, mode)
    gain_args = [a for a in fn["args"] if a["role"] in ("gain", "phi")]
    order = {"gain": [], "phi": []}
    for a in gain_args:
        order[a["role"]].append(a)
    begin = len(b.reals)
    for i, a in enumerate(order["gain"]):
        name, length = a["name"], int(a["length"])
        if name not in gains:
            raise FmuError(f"gain {name} of the {law} law has no value: the scenario has no sampled {law} case; "
                           f"give it (--gain {name}=...)")
        values = list(gains[name])
        labels = q_ind if length == nq else theta if length == len(theta) else None
        if labels is None or len(values) != length:
            raise FmuError(f"gain {name}: {len(values)} values for an argument of length {length}")
        b.block(f"GAIN{i + 1}" if name != "Gamma" else "GAMMA")
        for lab, v in zip(labels, values):
            if not (float(v) >= 0.0):
                raise FmuError(f"gain {name}_{lab} = {v!r} must be a non-negative number")
            b.real(f"{name}_{lab}", "parameter", "fixed", "exact", v, None, f"{law} gain {name} for {lab}",
                   "PARAMETER")
    for a in order["phi"]:
        b.block("PHI")
        v = float(gains.get(a["name"], 0.0))
        b.real(a["name"], "parameter", "fixed", "exact", v, None,
               "boundary layer of the switching term: 0 gives sgn(s), > 0 sat(s / phi)", "PARAMETER")
    end = len(b.reals)
    project = 0
    if law == "adaptive":
        if theta_hat0 is None or len(theta_hat0) != len(theta):
            raise FmuError(f"the adaptive law needs a start estimate of {len(theta)} base parameters")
        b.block("THETA0")
        for t, v in zip(theta, theta_hat0):
            b.real(f"theta_hat0_{t}", "parameter", "fixed", "exact", v, None, f"start estimate of {t}", "PARAMETER")
        box = projection_box(theta, gains, theta_hat0)
        if box is not None:
            project = 1
            for key, values, what in (("THETA_MIN", box[0], "lower"), ("THETA_MAX", box[1], "upper")):
                b.block(key)
                for t, v in zip(theta, values):
                    b.real(f"{key.lower()}_{t}", "parameter", "fixed", "exact", v, None,
                           f"{what} bound of the estimate of {t} (projection box)", "PARAMETER")
    elif any(k in gains for k in BOUND_KEYS):
        raise FmuError(f"theta_min / theta_max bound the adaptive law's estimate; the {law} law has none")
    return b.layout("controller", law=law, macros={"VR_GAINS_BEGIN": begin, "VR_GAINS_END": end,
                                                    "LAW": LAWS.index(law), "PROJECT": project})


BOUND_KEYS = ("theta_min", "theta_max")


def projection_box(theta: list[str], gains: dict, theta_hat0) -> tuple[list[float], list[float]] | None:
    """The adaptive estimate's box (theta_min, theta_max) from ``gains``, or
    None: both bounds or neither, one value per base parameter, finite,
    theta_min <= theta_max, and the start estimate inside (the rules of
    hmgen's C loop, sim/csrc/hmsim.c)."""
    given = [k for k in BOUND_KEYS if gains.get(k) is not None]
    if not given:
        return None
    if len(given) == 1:
        raise FmuError(f"{given[0]} given without {'theta_max' if given[0] == 'theta_min' else 'theta_min'}: "
                       f"the projection box needs both bounds or neither")
    lo, hi = ([float(v) for v in gains[k]] for k in BOUND_KEYS)
    for k, values in zip(BOUND_KEYS, (lo, hi)):
        if len(values) != len(theta):
            raise FmuError(f"{k}: {len(values)} values for {len(theta)} base parameters ({', '.join(theta)})")
        for t, v in zip(theta, values):
            if not math.isfinite(v):
                raise FmuError(f"{k}_{t} = {v!r} must be finite")
    for t, a, c, v in zip(theta, lo, hi, theta_hat0):
        if not a <= c:
            raise FmuError(f"theta_max_{t} = {c!r} is below theta_min_{t} = {a!r}")
        if not a <= float(v) <= c:
            raise FmuError(f"theta_hat0_{t} = {float(v)!r} lies outside the projection box [{a!r}, {c!r}]")
    return lo, hi
