"""``python -m hmgen.ident.excite``: a periodic excitation trajectory for identification.

    python -m hmgen.ident.excite --params params/table1.toml --out excitation.toml \\
        [--mechanism fivebar] [--period 4] [--harmonics 4] [--offset 0.39,0] [--rate 1.5,0] \\
        [--vmax 8] [--amax 80] [--margin 0.3] [--maxiter 4000] [--seed 0]

Each independent joint follows a finite Fourier series on top of an offset
and a mean speed (``--rate``: the CV joint's, where the machine has one):

    q_j(t) = offset_j + rate_j t + sum_k a_jk sin(k w t) + b_jk cos(k w t),  w = 2 pi / period

The coefficients minimise the condition number of the stacked regressor over
one period (the library's base-parameter regressor plus the viscous and
smooth-Coulomb friction columns ident.identify estimates, columns scaled to
unit norm so units do not decide), subject to: the loop closes at every
sample with the singularity measure (|det J_dep| over its column norms)
above ``--margin``, |dq_j| <= vmax and |ddq_j| <= amax.  The constraints
enter as penalties in a derivative-free search (Powell), because a sample
where the loop cannot close has no regressor to differentiate.

The output is a scenario fragment - [trajectory.<q>] tables in the
offset/rate/amplitude/omega/phase form of sim/scenarios/*.toml - to paste
over a scenario's trajectory (``sim/scenarios/identification_experiment.toml``
is such a scenario).  Exit codes: 0 ok, 2 bad input or no feasible design.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.progress import Progress
from hmgen.runtime.errors import HmgenError
from hmgen.runtime.geometry import Geometry
from .identification import estimate
from hmgen.ident.identification.experiment import Fourier

SAMPLES_PER_HARMONIC = 48
PENALTY = 100.0


@dataclass
class Design:
    trajectory: Fourier
    condition_number: float
    min_margin: float
    max_speed: np.ndarray
    max_accel: np.ndarray
    feasible: bool


class ExcitationError(HmgenError, ValueError):
    pass


class Problem:
    def __init__(self, lib, p, mode, period, harmonics, offset, rate, vmax, amax, margin):
        self.lib, self.p, self.mode = lib, np.asarray(p, dtype=float), int(mode)
        self.nq, self.K = lib.nq, int(harmonics)
        self.w = 2 * math.pi / period
        self.offset, self.rate = np.asarray(offset, float), np.asarray(rate, float)
        self.vmax, self.amax, self.margin = vmax, amax, margin
        self.t = np.arange(SAMPLES_PER_HARMONIC * self.K) * period / (SAMPLES_PER_HARMONIC * self.K)
        self.geo = Geometry(lib.meta, self.p)

    def trajectory(self, x) -> Fourier:
        ab = np.asarray(x, float).reshape(2, self.nq, self.K)
        return Fourier(self.w, self.offset, self.rate, ab[0], ab[1])

    def evaluate(self, x) -> Design | None:
        tr = self.trajectory(x)
        q, dq, ddq = tr.evaluate(self.t)
        try:
            Y = estimate.regressor_rows(self.lib, self.p, self.mode, q, dq, ddq)
            qdep = np.array([self.lib.dependent_angles(self.p, self.mode, qk) for qk in q])
        except (estimate.LoopError, HmgenError):
            return None
        A = Y.reshape(-1, Y.shape[2])
        norms = np.linalg.norm(A, axis=0)
        if np.any(norms == 0):
            return Design(tr, math.inf, 0.0, np.max(np.abs(dq), 0), np.max(np.abs(ddq), 0), False)
        cond = float(np.linalg.cond(A / norms))
        measure = float(np.min(self.geo.singularity_measure(np.concatenate([q, qdep], axis=1))))
        vm, am = np.max(np.abs(dq), axis=0), np.max(np.abs(ddq), axis=0)
        ok = measure >= self.margin and np.all(vm <= self.vmax * (1 + 1e-9)) and np.all(am <= self.amax * (1 + 1e-9))
        return Design(tr, cond, measure, vm, am, bool(ok))

    def cost(self, x) -> float:
        d = self.evaluate(x)
        if d is None:
            return 1e6
        viol = (np.sum(np.maximum(0.0, d.max_speed / self.vmax - 1)) + np.sum(np.maximum(0.0, d.max_accel / self.amax - 1))
                + max(0.0, (self.margin - d.min_margin) / self.margin))
        return math.log10(d.condition_number if math.isfinite(d.condition_number) else 1e12) + PENALTY * viol

    def start(self, rng) -> np.ndarray:
        # Amplitudes falling like 1/k^2 keep the accelerations of the
        # harmonics comparable; scaled to a quarter of the limits.
        k = np.arange(1, self.K + 1)
        amp = 0.25 * min(self.vmax / (self.w * self.K), self.amax / (self.w * self.K) ** 2 * self.K ** 2) / k ** 1.5
        x = rng.uniform(-1, 1, (2, self.nq, self.K)) * amp
        return x.ravel()


def design(lib, p, mode=1, period=4.0, harmonics=4, offset=None, rate=None, vmax=8.0, amax=80.0, margin=0.3,
           maxiter=4000, seed=0, restarts=3, progress=None) -> Design:
    """Powell from ``restarts`` random starts; ``progress(k, best, extra)``
    (a runtime.progress.Progress), if given, sees every cost evaluation."""
    nq = lib.nq
    offset = np.zeros(nq) if offset is None else np.asarray(offset, float)
    rate = np.zeros(nq) if rate is None else np.asarray(rate, float)
    prob = Problem(lib, p, mode, period, harmonics, offset, rate, vmax, amax, margin)
    rng = np.random.default_rng(seed)
    best, best_cost = None, math.inf
    cost = prob.cost
    for r in range(max(1, restarts)):
        if progress is not None:
            count, low = [0], [math.inf]

            def cost(x, r=r, count=count, low=low):
                # observes only: the optimiser sees the same values
                f = prob.cost(x)
                count[0] += 1
                low[0] = min(low[0], f)
                progress(count[0], min(low[0], best_cost),
                         f"start {r + 1}/{max(1, restarts)} (best so far: log10 condition number + penalty)")
                return f
        x0 = prob.start(rng)
        res = optimize.minimize(cost, x0, method="Powell", options={"maxfev": maxiter, "xtol": 1e-6})
        if res.fun < best_cost:
            best, best_cost = res.x, float(res.fun)
    d = prob.evaluate(best)
    if progress is not None:
        progress.done(f"best objective {best_cost:.6g} after {max(1, restarts)} starts")
    if d is None or not d.feasible:
        raise ExcitationError("no design met the constraints (loop closure, singularity margin "
                              f"{margin}, vmax {vmax} rad/s, amax {amax} rad/s^2); relax them or change --offset")
    return d


def fragment(d: Design, q_names, args_text: str) -> str:
    tr = d.trajectory
    lines = ["# Excitation trajectory from python -m hmgen.ident.excite " + args_text,
             f"# condition number of the stacked, column-scaled regressor (friction included): {d.condition_number:.4g}",
             f"# min singularity measure over the period: {d.min_margin:.3g}; "
             f"max |dq| {np.array2string(d.max_speed, precision=3)} rad/s; "
             f"max |ddq| {np.array2string(d.max_accel, precision=3)} rad/s^2", ""]
    K = tr.a.shape[1]
    for j, name in enumerate(q_names):
        amp = [math.hypot(tr.a[j, k], tr.b[j, k]) for k in range(K)]
        ph = [math.atan2(tr.b[j, k], tr.a[j, k]) for k in range(K)]
        om = [tr.omega * (k + 1) for k in range(K)]
        lines += [f"[trajectory.{name}]", f"offset = {float(tr.offset[j])!r}  # rad", f"rate = {float(tr.rate[j])!r}  # rad/s",
                  f"amplitude = [{', '.join(repr(float(a)) for a in amp)}]  # rad",
                  f"omega = [{', '.join(repr(float(w)) for w in om)}]  # rad/s",
                  f"phase = [{', '.join(repr(float(v)) for v in ph)}]  # rad", ""]
    return "\n".join(lines)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise ExcitationError(message)


def _vec(text, n, name):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise ExcitationError(f"--{name}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(v) != n:
        raise ExcitationError(f"--{name}: expected {n} values (one per independent joint), got {len(v)}")
    return v


def main(argv=None) -> int:
    ap = _Parser(prog="hmgen excite", description=__doc__.split("\n")[0])
    ap.add_argument("--params", required=True, type=arg_type("params"),
                    help="parameter TOML of the machine, or a packaged name (lengths decide the regressor)")
    ap.add_argument("--out", required=True, help="scenario fragment to write")
    ap.add_argument("--mechanism")
    ap.add_argument("--mode", type=int, default=1)
    ap.add_argument("--period", type=float, default=4.0, help="s")
    ap.add_argument("--harmonics", type=int, default=4)
    ap.add_argument("--offset", help="rad per joint, comma-separated")
    ap.add_argument("--rate", help="mean speed rad/s per joint, comma-separated")
    ap.add_argument("--vmax", type=float, default=8.0, help="rad/s")
    ap.add_argument("--amax", type=float, default=80.0, help="rad/s^2")
    ap.add_argument("--margin", type=float, default=0.3, help="minimum singularity measure")
    ap.add_argument("--maxiter", type=int, default=4000)
    ap.add_argument("--restarts", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    try:
        args = ap.parse_args(argv)
        for name in ("period", "vmax", "amax"):
            if not getattr(args, name) > 0:
                raise ExcitationError(f"--{name} must be > 0")
        if args.harmonics < 1 or args.harmonics > 8:
            raise ExcitationError("--harmonics must be 1..8 (the simulator takes at most 8 sine terms per joint)")
        from hmgen.runtime.binding import library
        from hmgen.runtime.params import load_params
        from hmgen.sim.run import check_output_file

        for name in ("period", "vmax", "amax", "margin"):
            if not math.isfinite(getattr(args, name)):
                raise ExcitationError(f"--{name} must be finite, got {getattr(args, name)}")
        if args.maxiter < 1 or args.restarts < 1:
            raise ExcitationError("--maxiter and --restarts must be >= 1")
        check_output_file(args.out, "--out")  # before the optimisation, not after it
        lib = library(args.mechanism)
        p = load_params(args.params, lib.prefix, lib=lib, check_geometry=False)
        offset = _vec(args.offset, lib.nq, "offset") if args.offset else None
        rate = _vec(args.rate, lib.nq, "rate") if args.rate else None
        d = design(lib, p, args.mode, args.period, args.harmonics, offset, rate, args.vmax, args.amax, args.margin,
                   args.maxiter, args.seed, args.restarts,
                   Progress("excite", enabled=not args.quiet, unit="evaluation"))
        text = fragment(d, lib.q_names, " ".join(argv if argv is not None else sys.argv[1:]))
    except (HmgenError, ValueError, FileNotFoundError) as exc:
        print(f"hmgen excite: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    tmp = out.with_name(f".{out.name}.partial")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        print(f"hmgen excite: --out {out}: writing failed: {exc.strerror or exc}", file=sys.stderr)
        return 4
    print(f"excitation: condition number {d.condition_number:.4g}, min singularity measure {d.min_margin:.3g} "
          f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
