"""One physical parameter set that reproduces identified base parameters exactly.

The base parameters are linear in each body's mass m, first moment h = m c
(c its mass-centre offset) and inertia about the proximal joint J = I + m c^2;
a point mass (a slider) contributes m alone.  The bodies are read off the
meta's theta expressions: mass m and offset c belong together where a
theta holds the monomial c^2 m, and the inertia in that same expression is
theirs.

With A the (ntheta x nz) map from z = (m, h, J per body) to theta, the
realisation solves

    min sum(((z - z_prior) / scale)^2)  s.t.  A z = theta_hat,
                                             m >= 0,  m J - h^2 >= 0  (I >= 0)

first without the inequalities (closed form); if that breaks one, with them
(SLSQP in the null space of A, so the equality holds by construction).  If no
point satisfies them, the base parameter whose equation, when released, makes
the problem feasible is named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy
from scipy import optimize

from hmgen.runtime.errors import HmgenError, LibraryStatusError

#: Largest relative mismatch of base_parameters(realisation) vs theta_hat.
EXACT_TOL = 1e-12
#: Relative margin the constrained solve keeps from m = 0 and I = 0, so the
#: final round-off cannot push a value past the library's >= 0 rule.
MARGIN = 1e-9


class RealisationError(HmgenError, ValueError):
    """No physically consistent parameter set reproduces theta-hat."""

    def __init__(self, message, implausible):
        super().__init__(message)
        self.implausible = implausible


@dataclass(frozen=True)
class Body:
    mass: str
    offset: str | None
    inertia: str | None


def bodies(meta: dict) -> list[Body]:
    specs = {s["name"]: s["role"] for s in meta["parameters"]}
    syms = {n: sympy.Symbol(n) for n in specs}
    exprs = [sympy.expand(sympy.sympify(t["expr"], locals=syms)) for t in meta["theta"]]
    out = []
    for m in (n for n, r in specs.items() if r == "mass"):
        offset = inertia = None
        for e in exprs:
            for term in sympy.Add.make_args(e):
                powers = term.as_powers_dict()
                if powers.get(syms[m]) == 1:
                    cs = [n for n, r in specs.items() if r == "offset" and powers.get(syms[n]) == 2]
                    if cs:
                        offset = cs[0]
                        inert = [n for n, r in specs.items() if r == "inertia" and e.coeff(syms[n]) != 0]
                        inertia = inert[0] if inert else None
        out.append(Body(m, offset, inertia))
    return out


class Realiser:
    """The linear map z -> theta of one mechanism at fixed lengths, and its inverse problem."""

    def __init__(self, lib, p_prior: np.ndarray):
        self.lib = lib
        self.names = list(lib.param_names)
        self.bodies = bodies(lib.meta)
        self.p_prior = np.asarray(p_prior, dtype=float).copy()
        self.z_names = []
        for b in self.bodies:
            self.z_names.append(b.mass)
            if b.offset:
                self.z_names += [f"{b.mass}*{b.offset}", f"{b.inertia}+{b.mass}*{b.offset}^2"]
        self.z_prior = self.to_z(self.p_prior)
        self.A = self._linear_map()

    def to_z(self, p) -> np.ndarray:
        z = []
        for b in self.bodies:
            m = p[self.names.index(b.mass)]
            z.append(m)
            if b.offset:
                c = p[self.names.index(b.offset)]
                inertia = p[self.names.index(b.inertia)] if b.inertia else 0.0
                z += [m * c, inertia + m * c * c]
        return np.array(z)

    def to_p(self, z) -> np.ndarray:
        p = self.p_prior.copy()
        k = 0
        for b in self.bodies:
            m = z[k]
            p[self.names.index(b.mass)] = m
            k += 1
            if b.offset:
                h, J = z[k], z[k + 1]
                k += 2
                c = h / m if m > 0 else 0.0
                p[self.names.index(b.offset)] = c
                if b.inertia:
                    p[self.names.index(b.inertia)] = J - h * c
        return p

    def _linear_map(self) -> np.ndarray:
        # Columns by finite differences, exact for a linear map; each step keeps
        # p valid (the library refuses a negative inertia): m up, |h| down, J up.
        z0 = self._valid_point()
        base = self.lib.base_parameters(self.to_p(z0))
        cols, k = [None] * z0.size, 0
        for b in self.bodies:
            steps = [(k, 0.5 * z0[k])]
            if b.offset:
                m, h, J = z0[k:k + 3]
                steps += [(k + 1, -0.5 * h if h else 0.1 * np.sqrt(m * J)), (k + 2, 0.5 * J)]
            for i, d in steps:
                z = z0.copy()
                z[i] += d
                cols[i] = (self.lib.base_parameters(self.to_p(z)) - base) / d
            k += 3 if b.offset else 1
        A = np.array(cols).T
        if not np.allclose(A @ z0, base, rtol=1e-9, atol=1e-12 * np.max(np.abs(base))):
            raise RealisationError("the base parameters are not linear in (m, m c, I + m c^2) for this "
                                   "mechanism; no realisation computed", None)
        return A

    def _valid_point(self) -> np.ndarray:
        z, k = self.z_prior.copy(), 0
        for b in self.bodies:
            if z[k] <= 0:
                z[k] = 1.0
            if b.offset:
                z[k + 2] = max(z[k + 2], z[k + 1] ** 2 / z[k]) + 1e-3 * (1.0 + abs(z[k + 2]))
                k += 3
            else:
                k += 1
        return z

    def _scale(self) -> np.ndarray:
        s = np.abs(self.z_prior)
        floor = 1e-3 * max(np.max(s), 1e-12)
        return np.maximum(s, floor)

    def violations(self, z) -> list[str]:
        out, k = [], 0
        for b in self.bodies:
            m = z[k]
            if m < 0:
                out.append(f"{b.mass} = {m:.4g} < 0")
            if b.offset:
                h, J = z[k + 1], z[k + 2]
                inertia = J - h * h / m if m > 0 else J
                if m > 0 and inertia < -1e-12 * max(abs(J), 1e-30):
                    out.append(f"{b.inertia or 'inertia of ' + b.mass} = {inertia:.4g} < 0")
                k += 3
            else:
                k += 1
        return out

    def _constraints(self, z) -> np.ndarray:
        c, k = [], 0
        for b in self.bodies:
            m = z[k]
            c.append(m)
            if b.offset:
                c.append(m * z[k + 2] - z[k + 1] ** 2)
                k += 3
            else:
                k += 1
        return np.array(c)

    def _solve(self, A, theta):
        s = self._scale()
        As = A * s
        u0 = self.z_prior / s
        # Least-norm correction of the prior onto A z = theta (scaled coordinates).
        u = u0 + np.linalg.pinv(As) @ (theta - As @ u0)
        if not self.violations(u * s):
            return u * s, True
        null = np.linalg.svd(As)[2][np.linalg.matrix_rank(As):].T
        cons_scale = np.abs(self._constraints(self.z_prior * 1.0)) + 1e-30
        res = optimize.minimize(lambda w: float(np.sum((u + null @ w - u0) ** 2)), np.zeros(null.shape[1]),
                                method="SLSQP",
                                constraints=[{"type": "ineq",
                                              "fun": lambda w: self._constraints((u + null @ w) * s) / cons_scale - MARGIN}],
                                options={"maxiter": 500, "ftol": 1e-14})
        z = (u + null @ res.x) * s
        return z, not self.violations(z)

    def realise(self, theta_hat) -> np.ndarray:
        """p (np,) with base_parameters(p) == theta_hat to EXACT_TOL relative."""
        theta_hat = np.asarray(theta_hat, dtype=float)
        z, ok = self._solve(self.A, theta_hat)
        if not ok:
            culprits = []
            for i, name in enumerate(self.lib.theta_names):
                keep = [k for k in range(self.A.shape[0]) if k != i]
                if self._solve(self.A[keep], theta_hat[keep])[1]:
                    culprits.append(name)
            what = (f"release {' or '.join(culprits)} and one exists" if culprits
                    else "no single base parameter explains it")
            raise RealisationError(
                f"no physically consistent parameter set reproduces theta-hat (closest needs "
                f"{'; '.join(self.violations(z))}); implausible base parameter: "
                f"{', '.join(culprits) if culprits else 'unknown'} ({what})", culprits)
        # A variable no base parameter depends on (a crank's mass: only its
        # first moment and inertia matter) keeps the prior's value exactly,
        # not the prior plus round-off.
        free = np.all(self.A == 0.0, axis=0)
        z[free] = self.z_prior[free]
        # Newton steps on the equality in full precision, then the check.
        p = self.to_p(z)
        try:
            for _ in range(3):
                err = self.lib.base_parameters(p) - theta_hat
                if np.max(np.abs(err)) <= EXACT_TOL * np.max(np.abs(theta_hat)) * 0.1:
                    break
                z = z - np.linalg.pinv(self.A) @ err
                p = self.to_p(z)
            rel = np.abs(self.lib.base_parameters(p) - theta_hat) / np.maximum(np.abs(theta_hat), 1e-300)
        except LibraryStatusError as exc:
            # theta-hat sits at the edge of the physical set (a biased
            # estimate can): the polishing step crossed it
            bad = [v for v in self.violations(z)] or [str(exc)]
            raise RealisationError(f"no physically consistent parameter set reproduces theta-hat to full "
                                   f"precision: the closest one polished leaves the physical set "
                                   f"({'; '.join(bad)})", None) from None
        if np.max(rel) > EXACT_TOL:
            raise RealisationError(f"realisation reproduces theta-hat only to {np.max(rel):.2g} relative", None)
        return p
