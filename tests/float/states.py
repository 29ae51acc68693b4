"""Inputs for the call table: parameter sets, consistent states, states at
and beyond the assembly boundary, and values for every input argument.

Consistency is decided by the independent reference (verify.reference),
never by the library under test: a state is "valid" when the reference
assembles it, and its singularity measure is the reference's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import harness  # noqa: F401  (puts the repository on sys.path)
from hmgen.verify import parameters as P
from hmgen.verify.reference import NotAssembled, Reference, Singular, closure, kinematics, solve
from hmgen.verify.sampling import coordinate_ranges

PARAMS_DIR = harness.REPO / "params"


@dataclass
class State:
    p: np.ndarray
    mode: int
    q: np.ndarray
    measure: float  # reference singularity measure; 0 if not assembled
    label: str  # parameter set
    kind: str  # "valid" | "near_singular" | "singular" | "not_assembled"


def library_measure(ref: Reference, p, mode, q) -> float:
    """The singularity measure as the headers define it, |det J_dep| over the
    product of its column norms (J_dep: the loop-closure Jacobian with
    respect to the dependent coordinates), on the reference's solution.

    For one dyad it is the dyad's own measure (|sin| between RRR arms, |cos|
    of an RRP link to its line); for several it is not their minimum (the
    reference's singularity_measure), and the libraries guard this one."""
    M = ref.machine(p)
    qf, _, _ = solve(M, int(mode), np.asarray(q, float))
    _, J = closure(M, kinematics(M, qf))
    Jd = J[:, M.nq:]
    return float(abs(np.linalg.det(Jd)) / np.prod(np.linalg.norm(Jd, axis=0)))


def classify(ref: Reference, p, mode, q) -> tuple[str, float]:
    """("valid", measure) | ("singular", 0) | ("not_assembled", 0), decided
    by the reference; the measure is :func:`library_measure`."""
    try:
        ref.singularity_measure(p, mode, q)
    except Singular:
        return "singular", 0.0
    except NotAssembled:
        return "not_assembled", 0.0
    return "valid", library_measure(ref, p, mode, q)


def mode_values(meta: dict) -> tuple:
    """The assembly modes the API accepts (+1, -1 for one dyad; a bit mask
    over the dyads when the meta says so)."""
    return tuple(int(m) for m in meta.get("modes", {"values": [1, -1]})["values"])


def bad_modes(meta: dict) -> tuple:
    """Integers the API must refuse as a mode."""
    valid = set(mode_values(meta))
    cands = (0, 1, -1, 2, -2, 3, 4, -3, 7, 2**31 - 1, -(2**31))
    return tuple(m for m in cands if m not in valid)


def given_sets(meta: dict) -> list[tuple[str, np.ndarray]]:
    """The committed parameter files of the mechanism (Table 1, Table 2 for
    the five-bar), by file stem."""
    return [(f.stem, P.load(f, meta)) for f in P.files_for(PARAMS_DIR, meta["prefix"])]


def first_set(meta: dict) -> np.ndarray:
    """The first committed parameter file's vector (Table 1 for the five-bar)."""
    sets = given_sets(meta)
    if not sets:
        raise FileNotFoundError(f"no parameter file with mechanism = {meta['prefix']!r} in {PARAMS_DIR}")
    return sets[0][1]


def parameter_sets(meta: dict, rng, n_random=2, n_boundary=2) -> list[tuple[str, np.ndarray]]:
    """The given sets, sets scaled around the first, and sets whose loop does
    not close everywhere (verify.parameters.random_sets)."""
    ref = Reference(meta)
    first_set(meta)
    sets = given_sets(meta)
    return sets + P.random_sets(ref, rng, sets[0][1], n_random, n_boundary)


def random_q(ref: Reference, rng, p) -> np.ndarray:
    half = np.array(coordinate_ranges(ref, p))
    return rng.uniform(-half, half)


def valid_states(ref, rng, p, label, n, min_measure=0.0, tries=20000) -> list[State]:
    """n states per mode with measure >= min_measure (and > 0)."""
    out = []
    for mode in ref.mode_values:
        got = 0
        for _ in range(tries):
            q = random_q(ref, rng, p)
            kind, m = classify(ref, p, mode, q)
            if kind == "valid" and m >= min_measure:
                out.append(State(np.asarray(p, float), mode, q, m, label, "valid"))
                got += 1
                if got == n:
                    break
    return out


def boundary_states(ref, rng, p, label, n, targets=(3e-2, 1.5e-2, 5e-3, 1e-3, 5e-5, 1e-6)) -> list[State]:
    """States close to the assembly boundary, per mode: for each of n random
    segments from an assembled q to one that does not assemble, bisect to the
    boundary, keeping the last inside point whose measure drops below each
    target and the first outside point (where the closed form's square-root
    argument is slightly negative: the case that used to set errno)."""
    out = []
    for mode in ref.mode_values:
        for _ in range(n):
            qa = qb = None
            for _ in range(2000):
                q = random_q(ref, rng, p)
                k = classify(ref, p, mode, q)[0]
                if k == "valid" and qa is None:
                    qa = q
                elif k == "not_assembled" and qb is None:
                    qb = q
                if qa is not None and qb is not None:
                    break
            if qa is None or qb is None:
                return out  # assembles everywhere (or nowhere): no boundary
            lo, hi = 0.0, 1.0
            pending = sorted(targets, reverse=True)
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                q = qa + mid * (qb - qa)
                kind, m = classify(ref, p, mode, q)
                if kind == "valid":
                    lo = mid
                    while pending and m < pending[0]:
                        pending.pop(0)
                        out.append(State(np.asarray(p, float), mode, q, m, label,
                                         "near_singular" if m >= 1e-4 else "singular"))
                else:
                    hi = mid
            q_out = qa + hi * (qb - qa)
            kind, _ = classify(ref, p, mode, q_out)
            out.append(State(np.asarray(p, float), mode, q_out, 0.0, label, kind))
    return out


def not_assembled_states(ref, rng, p, label, n) -> list[State]:
    out = []
    for mode in ref.mode_values:
        for _ in range(50 * n):
            q = random_q(ref, rng, p)
            if classify(ref, p, mode, q)[0] == "not_assembled":
                out.append(State(np.asarray(p, float), mode, q, 0.0, label, "not_assembled"))
                if sum(s.mode == mode for s in out) == n:
                    break
    return out


# Scales of the non-configuration inputs, by argument name (the meta's
# names; a new name must be added here, so it fails loudly).
_SCALES = {
    "dq": 8.0, "dq_des": 8.0,  # rad/s (m/s for a slider)
    "ddq": 40.0, "ddq_des": 40.0,  # rad/s^2
    "tau": 2.0,  # N m
    "F": 10.0,  # N, force at the output point
    "v": 8.0, "dv": 40.0,  # Slotine-Li reference velocity and acceleration
}
_GAINS = {"Kp": (10.0, 200.0), "Kv": (5.0, 50.0), "P": (20.0, 300.0), "Ks": (0.5, 10.0), "KD": (0.5, 5.0),
          "Gamma": (0.01, 1.0)}
# A base-parameter estimate: J [kg m^2] and m c [kg m] of hand-sized links.
_THETA = (1e-3, 5e-2)


# The RK4 step's h (a phi-role scalar): short, so its stages stay near the
# state; zero below RK4_MIN_MEASURE, where a stage moved by h dq could cross
# the float threshold or the assembly boundary that the state was sampled
# against (the step is then x itself, its statuses those of the state).
RK4_STEP = 1e-3
RK4_MIN_MEASURE = 0.05


def _ik_inputs(meta, state: State) -> dict:
    """The inverse kinematics' inputs at the state's own output point: its
    target, the chains' branch signs, the CV angle (verify/gate.py's
    reading of the reference geometry)."""
    from hmgen.verify.gate import ik_geometry, servo_inputs

    X, chains = ik_geometry(Reference(meta), state.p, state.mode, state.q)
    br = np.array([c["branch"] for c in chains])
    out = {"target": X, "branch": br}
    for f in meta["inverse_kinematics"]["servo_functions"]:
        out[f] = servo_inputs(meta, f, br, state.q)
    return out


def input_values(entry, state: State, rng, phi: float | None = None, meta: dict | None = None) -> dict:
    """{argument name: value} for every input of ``entry`` at ``state``."""
    nq = len(state.q)
    vals = {}
    ik = _ik_inputs(meta, state) if meta is not None and any(a.name == "target" for a in entry.inputs) else None
    servo = (meta or {}).get("inverse_kinematics", {}).get("servo_functions", {}).get(entry.short)
    for a in entry.inputs:
        n = a.slots
        if a.name == "q":
            vals[a.name] = state.q
        elif a.name == "x":  # the RK4 step's [q, dq], moderate speeds
            vals[a.name] = np.concatenate([state.q, rng.uniform(-1.0, 1.0, nq)])
        elif a.name == "h" and a.role == "phi":
            vals[a.name] = RK4_STEP if state.measure >= RK4_MIN_MEASURE else 0.0
        elif a.name == "target" and ik is not None:
            vals[a.name] = ik["target"]
        elif servo and a.name in ik[entry.short]:
            vals[a.name] = ik[entry.short][a.name]
        elif a.name == "branch" and ik is not None:
            vals[a.name] = ik["branch"]
        elif a.name == "q_des":
            # Near the configuration, as a tracking controller sees it.
            vals[a.name] = state.q + rng.normal(0.0, 0.05, nq)
        elif a.name == "theta_hat":
            vals[a.name] = rng.uniform(*_THETA, n)
        elif a.name in _SCALES:
            vals[a.name] = rng.uniform(-_SCALES[a.name], _SCALES[a.name], n)
        elif a.role == "gain" and a.name in _GAINS:
            vals[a.name] = rng.uniform(*_GAINS[a.name], n)
        elif a.role == "phi":
            vals[a.name] = rng.choice([0.0, 0.05, 0.2, 1.0]) if phi is None else phi
        elif meta is None and a.name == "target":  # IK without the meta: any point, reachable or not
            vals[a.name] = rng.uniform(-0.3, 0.3, 2)
        elif meta is None and a.name.startswith("branch"):
            vals[a.name] = rng.choice([-1.0, 1.0], n)
        elif meta is None and a.name[:1] == "q" and a.name[1:].isdigit():  # the servo form's CV angle
            vals[a.name] = rng.uniform(-np.pi, np.pi, n)
        else:
            raise KeyError(f"{entry.function}: no sampling rule for input {a.name!r} (role {a.role!r}); "
                           "add one to tests/float/states.py")
    return vals

