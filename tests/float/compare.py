"""The single-precision library against the double one, with error bounds
from the conditioning of each output.

Both libraries are called at the same inputs: the float ones, i.e. the
double library is evaluated at fl32(p), fl32(x), which are exact doubles.
So the difference is the float library's own rounding, not the rounding of
its inputs.  For each output element f_j the bound is

    |f32_j - f64_j| <= K_f * eps_f * (|f_j| + sum_i |df_j/dx_i| |x_i|),

over every input slot x_i (parameters included), with df/dx from central
differences of the DOUBLE library.  The sum is what a relative perturbation
of eps_f in every input moves f by: near a singular configuration the
derivatives grow (D like 1/measure^2, C like 1/measure^3), and so does the
bound, with no special case.

K = op_count / 2 per function (the meta's "op_count", at least 8).  To first
order, a float evaluation of a straight-line program returns the exact value
at inputs perturbed by at most n u relative (u = eps_f / 2), n the number of
roundings on the longest path from an input to the output (Higham, Accuracy
and Stability of Numerical Algorithms, ch. 3, gamma_n), and the final
rounding adds |f| u.  No path is longer than the function's operation count
(sinf, cosf, atan2f, sqrtf count once each and are within 1-2 ulp), so
n u <= op_count * eps_f / 2.  This is the worst case; rounding errors of
random sign give far less (the measured K needed is in docs/float.md), yet
even the largest K (forward_dynamics_jacobian, ~600) flags a float result
off by 1e-3 relative to its conditioning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import harness
import states as S
from hmgen.verify.reference import Reference

K_FLOOR = 8.0
EPS_F = float(np.finfo(np.float32).eps)
# Central-difference step, relative to |x_i|: truncation error ~ h^2 f''',
# round-off ~ eps_d |f| / h; 1e-6 keeps both far below the 1e-2 accuracy a
# bound needs, even at measure 1e-2 (the step moves the measure by ~1e-6).
REL_STEP = 1e-6
# The float library's singularity threshold is compared with the reference
# measure, which the float evaluation reproduces to ~1e-5 relative at 1e-2:
# states within 5 % of the threshold are not used to check the refusal.
THRESHOLD_MARGIN = 0.05
# Below the float threshold the float library must refuse.  At a fold of a
# dyad the closure margin is quadratic in the measure (RRR: the height of
# the triangle squared; RRP: 1 - sin^2 = cos^2), so in float it is lost in
# rounding (~c eps_f, c of a few tens) once measure^2 < c eps_f: there the
# closed form cannot tell "barely closes" from "barely does not", and
# ERR_NOT_ASSEMBLED is as right as ERR_SINGULAR.  ERR_SINGULAR itself is
# required from sqrt(64 eps_f) = 2.8e-3 up to the threshold.
MEASURE_RESOLVED = float(np.sqrt(64 * np.finfo(np.float32).eps))


def fl32(x):
    return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


@dataclass
class Point:
    """One comparison: a function (variant) at one state."""

    function: str  # short name, with a variant tag for sliding mode
    state: S.State
    guarded: bool  # the function checks the configuration (declares ERR_SINGULAR)
    st64: int
    st32: int
    f64: np.ndarray = field(default_factory=lambda: np.zeros(0))
    f32: np.ndarray = field(default_factory=lambda: np.zeros(0))
    scale: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def both_ok(self) -> bool:
        return self.st64 == 0 and self.st32 == 0

    @property
    def ratio(self) -> float:
        """max_j |f32 - f64| / (eps_f * scale_j): the K this point needs."""
        d = np.abs(self.f32 - self.f64)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(d == 0, 0.0, d / (EPS_F * self.scale))
        return float(np.max(r, initial=0.0))

    @property
    def rel(self) -> float:
        """Normwise relative error max_j |f32 - f64| / max_j |f64|."""
        den = float(np.max(np.abs(self.f64), initial=0.0))
        d = float(np.max(np.abs(self.f32 - self.f64), initial=0.0))
        return 0.0 if d == 0 else (d / den if den > 0 else np.inf)


def variants(h: harness.Harness):
    """(label, short, phi): each function once, sliding mode with the
    paper's boundary layer and with sgn (phi = 0)."""
    out = []
    for short in h.functions():
        e = h.entries[(short, "double", "flat")]
        if any(a.role == "phi" and a.name != "h" for a in e.inputs):  # h: the RK4 step, fixed
            out += [(f"{short} (phi=0.2)", short, 0.2), (f"{short} (sgn)", short, 0.0)]
        else:
            out.append((short, short, None))
    return out


def conditioning(h, short, p, mode, x, f0):
    """|f| + sum_i |df/dx_i| |x_i| per output, over p and the inputs, from
    central differences of the double library (flat form)."""
    key = (short, "double", "flat")
    z = np.concatenate([p, x])
    idx = np.flatnonzero(z)
    steps = REL_STEP * np.abs(z[idx])
    Z = np.repeat(z[None, :], 2 * len(idx), axis=0)
    rows = np.arange(len(idx))
    Z[2 * rows, idx] += steps
    Z[2 * rows + 1, idx] -= steps
    npar = len(p)
    st, F, _ = h.call_batch(key, Z[:, :npar], mode, Z[:, npar:])
    if np.any(st != 0):
        i = idx[np.flatnonzero(st != 0)[0] // 2]
        raise RuntimeError(f"{short}: a central-difference step of input {i} left the valid set "
                           f"(statuses {sorted(set(st.tolist()))}); the state is too close to a boundary")
    dfdz = (F[0::2] - F[1::2]) / (2 * steps[:, None])
    return np.abs(f0) + np.abs(dfdz).T @ np.abs(z[idx])


def compare(h, label, short, phi, state, rng, p32=None) -> Point:
    """``short`` at ``state`` in both precisions; ``p32`` (default: the
    state's p) replaces the float library's parameters, so a test can
    check that a wrong float result is caught."""
    e = h.entries[(short, "double", "flat")]
    vals = S.input_values(e, state, rng, phi=phi, meta=h.meta)
    p = fl32(state.p)
    x = fl32(h.pack(e.key, vals))
    st64, f64, _ = h.call((short, "double", "flat"), p, state.mode, x)
    st32, f32, _ = h.call((short, "float", "flat"), p if p32 is None else fl32(p32), state.mode, x)
    declared = next(f["statuses"] for f in h.meta["functions"] if f["name"] == e.function)
    pt = Point(label, state, "ERR_SINGULAR" in declared, st64, st32)
    if st64 == 0 and st32 == 0:
        pt.f64, pt.f32 = f64, f32
        pt.scale = conditioning(h, short, p, state.mode, x, f64)
    return pt


def near_threshold_states(ref, rng, p, label, n, float_tol):
    """States on both sides of the float threshold, by bisection towards the
    assembly boundary (classified later, on the float grid)."""
    targets = (3 * float_tol, 1.5 * float_tol, float_tol * (1 + 2 * THRESHOLD_MARGIN),
               float_tol * (1 - 2 * THRESHOLD_MARGIN), 0.5 * float_tol, 0.1 * float_tol, 0.03 * float_tol)
    return [s for s in S.boundary_states(ref, rng, p, label, n, targets=targets) if s.measure > 0]


def on_float_grid(ref, s: S.State, meta) -> S.State | None:
    """``s`` with p and q rounded to float and classified there by the
    reference: "accept" (measure above the float threshold), "refuse"
    (below it, above the double one), or None (within the margins of either
    threshold, or no longer assembled)."""
    tol32 = float(meta["precisions"]["float"]["singularity_tol"])
    tol64 = float(meta["precisions"]["double"]["singularity_tol"])
    p, q = fl32(s.p), fl32(s.q)
    kind, m = S.classify(ref, p, s.mode, q)
    if kind != "valid":
        return None
    if m >= tol32 * (1 + THRESHOLD_MARGIN):
        kind = "accept"
    elif tol64 * (1 + THRESHOLD_MARGIN) <= m <= tol32 * (1 - THRESHOLD_MARGIN):
        kind = "refuse"
    else:
        return None
    return S.State(p, s.mode, q, m, s.label, kind)


def verification_states(meta, rng, n_valid=4, n_near=2, n_random=2, n_boundary=2):
    """[State] on the float grid: valid states (measure >= 0.05) of the
    committed parameter files and random sets, and states either side of
    the float threshold from the boundary sets."""
    ref = Reference(meta)
    tol32 = float(meta["precisions"]["float"]["singularity_tol"])
    raw = []
    for label, p in S.parameter_sets(meta, rng, n_random=n_random, n_boundary=n_boundary):
        raw += S.valid_states(ref, rng, p, label, n_valid, min_measure=0.05)
        raw += near_threshold_states(ref, rng, p, label, n_near, tol32)
    return [t for t in (on_float_grid(ref, s, meta) for s in raw) if t is not None]


def run(h, sts, rng, perturb=None):
    """Every variant at every state: [Point].  ``perturb(p) -> p32``
    (optional) changes the float library's parameters."""
    return [compare(h, label, short, phi, s, rng, None if perturb is None else perturb(s.p))
            for label, short, phi in variants(h) for s in sts]


def ik_chain_measure(ref: Reference, function: str, s) -> float | None:
    """The inverse kinematics' own singularity measure at the state (|sin| at
    the elbow of each chain it solves, from the reference's positions), or
    None for a function that is not inverse kinematics.  Its refusals follow
    this measure, not the state's: a crank-coupler pair can be straight
    where the dependent-coordinate Jacobian is well conditioned."""
    ik = ref.meta.get("inverse_kinematics") or {}
    if not ik.get("available"):
        return None
    if function == "inverse_kinematics":
        coords = [c["coordinate"] for c in ik["chains"]]
    elif function in ik.get("servo_functions", {}):
        coords = [ik["servo_functions"][function]["servo"]]
    else:
        return None
    from hmgen.verify.gate import ik_geometry
    _, chains = ik_geometry(ref, s.p, s.mode, s.q)
    return min(c["measure"] for c, spec in zip(chains, ik["chains"]) if spec["coordinate"] in coords)


def status_disagreements(h, points):
    """Where the double library accepts a consistent state whose measure is
    above the float threshold, the float library must accept it too (for
    inverse kinematics: the measure of the chains it solves, with a factor
    2 for the float rounding of that measure)."""
    tol32 = h.meta["precisions"]["float"]["singularity_tol"]
    tol64 = h.meta["precisions"]["double"]["singularity_tol"]
    ref = Reference(h.meta)
    out = []
    for pt in points:
        s = pt.state
        m_ik = ik_chain_measure(ref, pt.function, s)
        if m_ik is not None and (m_ik < 2 * tol32 if pt.st64 == 0 else m_ik < 100 * tol64):
            continue  # near the solved chains' own singularity or reach limit: a refusal is right
        short = pt.function.split(" (")[0]  # without the sliding-mode variant tag
        steps = any(a.name == "x_next" for a in h.entries[(short, "double", "flat")].outputs)
        if pt.st64 != 0 and steps and pt.st64 in (h.status["ERR_NOT_ASSEMBLED"], h.status["ERR_SINGULAR"],
                                                  h.status["ERR_SINGULAR_INERTIA"]):
            continue  # a step judges its RK4 stages, which a large torque takes elsewhere, not q alone
        if pt.st64 != 0:
            out.append(f"{pt.function} at {s.label} mode {s.mode:+d} q={s.q}: double returned "
                       f"{h.status_name.get(pt.st64, pt.st64)} at a consistent state (measure {s.measure:.3g})")
        elif s.kind == "accept" and pt.st32 != 0:
            out.append(f"{pt.function} at {s.label} mode {s.mode:+d} q={s.q} (measure {s.measure:.3g}): "
                       f"double OK, float returned {h.status_name.get(pt.st32, pt.st32)}")
    return out


def refusal_problems(h, points):
    """Below its own threshold (and above the double one) the float library
    refuses: ERR_SINGULAR, or ERR_NOT_ASSEMBLED where the closure margin is
    below float resolution (MEASURE_RESOLVED)."""
    sing, na = h.status["ERR_SINGULAR"], h.status["ERR_NOT_ASSEMBLED"]
    out = []
    for pt in points:
        s = pt.state
        if s.kind != "refuse" or not pt.guarded or pt.st64 != 0:
            continue
        allowed = (sing,) if s.measure >= MEASURE_RESOLVED else (sing, na)
        if pt.st32 not in allowed:
            out.append(f"{pt.function} at {s.label} mode {s.mode:+d} q={s.q} (measure {s.measure:.3g}): float "
                       f"returned {h.status_name.get(pt.st32, pt.st32)}, expected "
                       f"{' or '.join(h.status_name[a] for a in allowed)}")
    return out


def k_bound(h, short: str) -> float:
    """K of the bound for ``short``: op_count / 2, at least K_FLOOR."""
    fn = next(f for f in h.meta["functions"] if f["name"] == f"{h.prefix}_{short}")
    return max(K_FLOOR, 0.5 * float(fn["op_count"]))


def bound_problems(h, points):
    out = []
    for pt in points:
        k = k_bound(h, pt.function.split()[0])
        if pt.both_ok and pt.ratio > k:
            out.append(f"{pt.function} at {pt.state.label} mode {pt.state.mode:+d} q={pt.state.q} (measure "
                       f"{pt.state.measure:.3g}): |f32 - f64| = {np.max(np.abs(pt.f32 - pt.f64)):.3g} needs "
                       f"K = {pt.ratio:.3g} > {k:g}")
    return out
