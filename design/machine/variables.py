"""The decision vector of a co-design and what it determines.

``Layout(spec, model, p0, drive)`` lists the variables in blocks (name,
size, bounds); :meth:`Layout.params` turns a decision vector (numbers or
CasADi symbols) into the mechanism's parameter vector p (free geometry;
each link's bar, stretched with its length when ``scale_bars``, composed
with its counterweights by :mod:`.composition`), and :meth:`Layout.motion`
into the joint motion at given cycle angles theta:

- ``drive = "hm"``: the CV crank at constant speed, q_cv = phase + theta; the
  servo a truncated Fourier series in theta, c0 + sum a_j cos j theta +
  b_j sin j theta (periodic by construction);
- ``drive = "direct"``: the servo crank locked (a variable angle, the crank
  replaced by ground) and the CV crank driven by the direct servo,
  q_cv = phase + theta + Fourier (``rotate``) or phase + Fourier (``swing``).

Rates follow from d/dt = rate * d/dtheta, so q, dq, ddq are explicit in the
variables and the derived model's Functions give every torque.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .composition import Part, compose, disc_inertia, scaled_bar
from .errors import SpecError

NAME = re.compile(r"[A-Za-z_]\w*")


@dataclass(frozen=True)
class Block:
    name: str
    size: int
    lo: np.ndarray
    hi: np.ndarray
    offset: int


def link_parameters(meta: dict) -> dict:
    """link name -> {"length", "com", "mass", "inertia"}: the parameter names of each link body."""
    out = {}
    for b in meta["mechanism"]["bodies"]:
        if b.get("type") != "link":
            continue
        names = {"length": b["points"][-1]["along"], "com": b["com"]["along"], "mass": b["mass"],
                 "inertia": b["inertia"]}
        if all(NAME.fullmatch(str(v)) for v in names.values()):
            out[b["name"]] = names
    return out


def fourier_basis(theta, K: int):
    """(C, S, j): cos(j theta), sin(j theta) for j = 1..K, shape (len(theta), K)."""
    j = np.arange(1, K + 1)
    th = np.asarray(theta, dtype=float)[:, None] * j[None, :]
    return np.cos(th), np.sin(th), j.astype(float)


class Layout:
    """Decision-variable layout of one drive (see the module docstring)."""

    def __init__(self, spec, model, p0: np.ndarray, drive: str, fixed: dict | None = None):
        self.spec, self.model, self.drive = spec, model, drive
        self.p0 = np.asarray(p0, dtype=float)
        self.pnames = [p["name"] for p in sorted(model.meta["parameters"], key=lambda p: p["index"])]
        self.pindex = {n: i for i, n in enumerate(self.pnames)}
        self.links = link_parameters(model.meta)
        self.fixed = dict(fixed or {})
        self.blocks: list[Block] = []
        self.nx = 0
        for name in spec.geometry:
            if name not in self.pindex:
                raise SpecError(f"{spec.path}: [variables] geometry.{name}: {spec.mechanism} has no parameter {name!r} "
                                f"(it has {', '.join(self.pnames)})")
        for cw in spec.counterweights:
            if cw.link not in self.links:
                raise SpecError(f"{spec.path}: [variables] counterweights.{cw.link}: {spec.mechanism} has no link "
                                f"{cw.link!r} with single-parameter mass properties (links: {', '.join(self.links)})")
        for name, (lo, hi) in spec.geometry.items():
            self._add(f"geometry.{name}", 1, lo, hi)
        for cw in spec.counterweights:
            self._add(f"cw.{cw.link}.mass", 1, *cw.mass)
            self._add(f"cw.{cw.link}.position", 1, *cw.position)
        if drive == "hm":
            if spec.flywheel is not None:
                self._add("flywheel", 1, *spec.flywheel)
            K = spec.harmonics
            self._add("servo.c0", 1, -math.pi, math.pi)
        else:
            K = spec.direct_harmonics
            self._add("lock", 1, *spec.direct_servo)
            if spec.direct_crank == "swing":
                pass
        self.K = K
        if K:
            self._add("motion.a", K, -spec.amplitude, spec.amplitude)
            self._add("motion.b", K, -spec.amplitude, spec.amplitude)
        ph = spec.cv_phase if spec.cv_phase is not None else (0.0, 0.0)
        if drive == "direct" and spec.direct_crank == "swing":
            ph = (-math.pi, 2 * math.pi)  # the swing's mean crank angle
        self._add("phase", 1, *ph)
        self._add("theta_top", 1, 0.0, 2 * math.pi)
        self._add("peak", 1, 0.0, 1e3)
        if drive == "hm":
            self._add("energy_max", 1, -1e3, 1e3)
            self._add("energy_min", 1, -1e3, 1e3)
        for name, v in self.fixed.items():
            b = self.block(name)
            b.lo[:] = v
            b.hi[:] = v

    def _add(self, name, size, lo, hi):
        self.blocks.append(Block(name, size, np.full(size, float(lo)), np.full(size, float(hi)), self.nx))
        self.nx += size

    def block(self, name) -> Block:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def has(self, name) -> bool:
        return any(b.name == name for b in self.blocks)

    def get(self, x, name):
        b = self.block(name)
        return x[b.offset] if b.size == 1 else x[b.offset:b.offset + b.size]

    def bounds(self):
        lo = np.concatenate([b.lo for b in self.blocks])
        hi = np.concatenate([b.hi for b in self.blocks])
        return lo, hi

    def pack(self, values: dict) -> np.ndarray:
        x = np.zeros(self.nx)
        for b in self.blocks:
            v = values.get(b.name, 0.0)
            x[b.offset:b.offset + b.size] = np.broadcast_to(np.asarray(v, dtype=float), (b.size,))
        return x

    def unpack(self, x) -> dict:
        x = np.asarray(x, dtype=float).ravel()
        return {b.name: (float(x[b.offset]) if b.size == 1 else x[b.offset:b.offset + b.size].copy())
                for b in self.blocks}

    # ---- parameters -------------------------------------------------------
    def params(self, x):
        """The parameter vector p (np,) of decision vector ``x`` (a CasADi vector or numpy)."""
        symbolic = isinstance(x, (ca.SX, ca.MX))
        vals = [self.p0[i] for i in range(len(self.pnames))]
        for name in self.spec.geometry:
            vals[self.pindex[name]] = self.get(x, f"geometry.{name}")
        weights = {}
        for cw in self.spec.counterweights:
            m = self.get(x, f"cw.{cw.link}.mass")
            weights.setdefault(cw.link, []).append(Part(m, self.get(x, f"cw.{cw.link}.position"),
                                                        disc_inertia(m, cw.radius)))
        for link, names in self.links.items():
            L = names["length"]
            bar = Part(self.p0[self.pindex[names["mass"]]], self.p0[self.pindex[names["com"]]],
                       self.p0[self.pindex[names["inertia"]]])
            changed = False
            if self.spec.scale_bars and L in self.spec.geometry:
                bar = scaled_bar(bar, vals[self.pindex[L]], self.p0[self.pindex[L]])
                changed = True
            if link in weights:
                bar = compose(bar, weights[link])
                changed = True
            if changed:
                vals[self.pindex[names["mass"]]] = bar.mass
                vals[self.pindex[names["com"]]] = bar.position
                vals[self.pindex[names["inertia"]]] = bar.inertia
        if symbolic:
            return ca.vertcat(*vals)
        return np.array([float(v) for v in vals])

    def param_values(self, x) -> dict:
        p = self.params(np.asarray(x, dtype=float))
        return {n: float(v) for n, v in zip(self.pnames, p)}

    # ---- motion -----------------------------------------------------------
    def motion(self, x, theta, theta_sym=None):
        """q, dq, ddq (each 2 x n CasADi) at cycle angles ``theta`` (numpy, n)
        or, with ``theta_sym`` (a scalar symbol), at that one angle."""
        w = self.spec.rate
        cv = self.spec.cv_joint
        sv = 1 - cv
        phase = self.get(x, "phase")
        if theta_sym is not None:
            th = theta_sym
            j = np.arange(1, self.K + 1, dtype=float)
            C = ca.horzcat(*[ca.cos(jj * th) for jj in j]) if self.K else None
            S = ca.horzcat(*[ca.sin(jj * th) for jj in j]) if self.K else None
            n = 1
        else:
            th = ca.DM(np.asarray(theta, dtype=float))
            C, S, j = fourier_basis(theta, self.K)
            C, S = ca.DM(C), ca.DM(S)
            n = len(theta)
        if self.K:
            a, b = self.get(x, "motion.a"), self.get(x, "motion.b")
            jd = ca.DM(j)
            f = ca.mtimes(C, a) + ca.mtimes(S, b)
            f1 = ca.mtimes(S, -(jd * a)) + ca.mtimes(C, jd * b)
            f2 = -(ca.mtimes(C, (jd ** 2) * a) + ca.mtimes(S, (jd ** 2) * b))
        else:
            f = f1 = f2 = ca.DM.zeros(n, 1)
        one = ca.DM.ones(n, 1)
        rows_q, rows_dq, rows_ddq = [None, None], [None, None], [None, None]
        if self.drive == "hm":
            rows_q[cv], rows_dq[cv], rows_ddq[cv] = phase + th, w * one, 0 * one
            c0 = self.get(x, "servo.c0")
            rows_q[sv], rows_dq[sv], rows_ddq[sv] = c0 + f, w * f1, w * w * f2
        else:
            lock = self.get(x, "lock")
            rows_q[sv], rows_dq[sv], rows_ddq[sv] = lock * one, 0 * one, 0 * one
            if self.spec.direct_crank == "rotate":
                rows_q[cv], rows_dq[cv], rows_ddq[cv] = phase + th + f, w * (1 + f1), w * w * f2
            else:
                rows_q[cv], rows_dq[cv], rows_ddq[cv] = phase + f, w * f1, w * w * f2
        return (ca.horzcat(*rows_q).T, ca.horzcat(*rows_dq).T, ca.horzcat(*rows_ddq).T)

    @property
    def motor(self) -> int:
        """Index of the joint whose motor the objective is about (the servo; the direct drive's crank)."""
        return 1 - self.spec.cv_joint if self.drive == "hm" else self.spec.cv_joint
