"""Servo motions that make a hybrid machine's output follow a given law.

With the constant-velocity (CV) coordinate a known function of time, the
servo coordinate that puts the output on a desired value is a
one-dimensional root: Newton on the output position, with the derivative
from the library's own output Jacobian.  The result is fitted by a
Fourier series in the CV period, the trajectory form scenarios take
(``offset + rate t + sum a_k sin(k w t + phi_k)``).

Used to write the seven-bar scenario's ram dwell (``python -m
design.servo_motion``); motion *optimisation* is a separate question.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.binding import library
from hmgen.runtime.params import load_params


class ServoMotionError(ValueError):
    """No servo angle puts the output where asked (out of reach or singular)."""


def servo_angles(lib, p, mode, q_cv, target, *, cv_index=0, output_axis=1, q0=0.0, tol=1e-13, iters=50):
    """Servo coordinate at each CV coordinate in ``q_cv`` that puts the
    output point's ``output_axis`` component (0: x, 1: y) on ``target``.

    Newton from ``q0``, warm-started along the samples; raises
    :class:`ServoMotionError` naming the sample where it fails."""
    servo = 1 - cv_index
    q = np.zeros(2)
    zero = np.zeros(2)
    out = np.empty(len(q_cv))
    guess = float(q0)
    for i, (qc, y) in enumerate(zip(q_cv, target)):
        q[cv_index], q[servo] = qc, guess
        for _ in range(iters):
            x, _, _, J = lib.output_kinematics(p, mode, q, zero, zero)
            r = x[output_axis] - y
            d = J[output_axis, servo]
            if abs(d) < 1e-9:
                raise ServoMotionError(f"sample {i} (CV angle {qc:.6g} rad): the servo cannot move the output "
                                       f"there (d output / d servo = {d:.3g})")
            q[servo] -= r / d
            if abs(r) < tol:
                break
        else:
            raise ServoMotionError(f"sample {i} (CV angle {qc:.6g} rad): Newton did not reach the target "
                                   f"{y:.6g} m (residual {r:.3g} m)")
        out[i] = guess = q[servo]
    return out


def fourier_fit(theta, values, n_harmonics):
    """Least-squares ``values ~ c0 + sum_k a_k sin(k theta + phi_k)``,
    ``theta`` uniform over one period [0, 2 pi).  Returns (c0, a, phi)."""
    cols = [np.ones_like(theta)]
    for k in range(1, n_harmonics + 1):
        cols += [np.sin(k * theta), np.cos(k * theta)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), values, rcond=None)
    s, c = coef[1::2], coef[2::2]
    return float(coef[0]), np.hypot(s, c), np.arctan2(c, s)


def dwell_profile(theta, natural, start, stop, ramp):
    """The natural output curve, held at its value at ``start`` from
    ``start`` to ``stop`` (radians of CV angle), blended in and out over
    ``ramp`` by a smooth (C^2) step: a dwell."""
    hold = np.interp(start, theta, natural)

    def step(x):  # 0 -> 1 over [0, 1], zero first and second derivative at both ends
        x = np.clip(x, 0.0, 1.0)
        return x ** 3 * (10 - 15 * x + 6 * x ** 2)

    w = step((theta - (start - ramp)) / ramp) * (1 - step((theta - stop) / ramp))
    return (1 - w) * natural + w * hold


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen servo-motion", description=__doc__.split("\n\n")[0])
    ap.add_argument("--mechanism", default="sevenbar")
    ap.add_argument("--params", required=True, type=arg_type("params"),
                    help="parameter TOML, or a packaged name (e.g. sevenbar)")
    ap.add_argument("--mode", type=int, default=0)
    ap.add_argument("--cv-speed", type=float, required=True, help="CV crank speed [rad/s]")
    ap.add_argument("--cv-phase", type=float, default=0.0, help="CV angle at t = 0 [rad]")
    ap.add_argument("--dwell", type=float, nargs=2, metavar=("START", "STOP"), required=True,
                    help="CV angles [rad] between which the output holds still")
    ap.add_argument("--ramp", type=float, default=0.6, help="CV angle over which the dwell blends in [rad]")
    ap.add_argument("--harmonics", type=int, default=8)
    ap.add_argument("--samples", type=int, default=720)
    args = ap.parse_args(argv)
    lib = library(args.mechanism)
    p = load_params(args.params, args.mechanism)
    theta = np.linspace(0.0, 2 * math.pi, args.samples, endpoint=False)
    q_cv = args.cv_phase + theta
    zero = np.zeros(2)
    natural = np.array([lib.output_kinematics(p, args.mode, np.array([qc, 0.0]), zero, zero)[0][1] for qc in q_cv])
    target = dwell_profile(theta, natural, *args.dwell, args.ramp)
    try:
        q2 = servo_angles(lib, p, args.mode, q_cv, target)
    except ServoMotionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    c0, a, phi = fourier_fit(theta, q2, args.harmonics)
    w = args.cv_speed
    fit = c0 + sum(ak * np.sin((k + 1) * theta + pk) for k, (ak, pk) in enumerate(zip(a, phi)))
    achieved = np.array([lib.output_kinematics(p, args.mode, np.array([qc, qs]), zero, zero)[0][1]
                         for qc, qs in zip(q_cv, fit)])
    inside = (theta >= args.dwell[0]) & (theta <= args.dwell[1])
    print(f"# servo motion for a dwell over CV angles [{args.dwell[0]}, {args.dwell[1]}] rad "
          f"(natural stroke {natural.max() - natural.min():.4f} m)")
    print(f"# fit with {args.harmonics} harmonics: max servo fit error {np.max(np.abs(fit - q2)):.3g} rad, "
          f"output error {np.max(np.abs(achieved - target)) * 1e3:.3g} mm; "
          f"output travel during the dwell {np.ptp(achieved[inside]) * 1e3:.3g} mm")
    print("offset = " + repr(c0))
    print("rate = 0.0")
    print("amplitude = [" + ", ".join(repr(float(x)) for x in a) + "]")
    print("omega = [" + ", ".join(repr((k + 1) * w) for k in range(len(a))) + "]")
    # theta = w t, so the k-th harmonic of the CV angle is sin(k w t + phi_k)
    print("phase = [" + ", ".join(repr(float(pk)) for pk in phi) + "]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
