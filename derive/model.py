"""Assemble the full derived model of a mechanism description.

:func:`derive_model` is the single entry point of ``derive/``: it runs the
kinematics, the Lagrangian and the base-parameter reduction and returns one
immutable :class:`DerivedModel` holding SymPy expressions only.  Model
quantities are expressed in the *standard* inertial parameters (symbols
``J1, MX1, M1, ...``) - compact, and linear - and
``standard_values`` maps those to the physical parameters (m, Lc, I).  Use
:meth:`DerivedModel.physical` to get an expression in the physical
parameters of the mechanism description.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from .base_parameters import BaseParameters, derive_base_parameters
from .control_laws import ControlLaws, derive_control_laws
from .kinematics import Kinematics, derive_kinematics
from .lagrangian import Dynamics, derive_dynamics, standard_parameter_values
from .mechanism import Mechanism


@dataclass(frozen=True)
class DerivedModel:
    """Everything derived from one mechanism description.

    Attributes
    ----------
    mechanism : Mechanism
    kinematics : Kinematics
    dynamics : Dynamics
    base : BaseParameters
    control : ControlLaws
    standard_values : dict
        Standard parameter symbol -> expression in physical parameters.
    """

    mechanism: Mechanism
    kinematics: Kinematics
    dynamics: Dynamics
    base: BaseParameters
    control: ControlLaws
    standard_values: dict

    # Short names for the quantities the paper and users talk about.
    @property
    def params(self):
        return self.mechanism.parameter_symbols

    @property
    def q_ind(self):
        return self.mechanism.q_ind

    @property
    def q_dep(self):
        return self.mechanism.q_dep

    @property
    def q_all(self):
        return self.kinematics.q_all

    @property
    def dq(self):
        return self.dynamics.dq

    @property
    def ddq(self):
        return self.dynamics.ddq

    @property
    def mode(self):
        return self.mechanism.mode

    @property
    def modes(self):
        return self.mechanism.mode_symbols

    def physical(self, expr):
        """Substitute the standard parameters by their physical expressions."""
        return expr.xreplace(self.standard_values)

    def expand_intermediates(self, expr):
        """Substitute the intermediate symbols (dependent velocities) by
        their expressions in q_all and dq."""
        for sym, val in reversed(self.dynamics.intermediates):
            expr = expr.xreplace({sym: val})
        return expr

    def at_configuration(self, expr):
        """Substitute the closed-form dependent coordinates (expressions in
        q_ind, parameters and mode) for q_dep."""
        return expr.xreplace(dict(zip(self.q_dep, self.kinematics.q_dep_solution)))

    def lambdify(self, expr, modules="math"):
        """Numeric function ``f(p, mode, q, dq=0, ddq=0)`` of a model
        expression, evaluated at the consistent configuration (q_dep from
        the closed form).  ``p`` is the flat parameter vector.

        The dependent angles are computed first and passed as arguments:
        substituting the closed form into a large expression would make
        SymPy's CSE (and the lambdified code) many times larger."""
        full = self.physical(self.expand_intermediates(sp.sympify(expr)))
        if isinstance(full, sp.MatrixBase):
            full = full.tolist()  # the math module has no Matrix; nested lists it has
        dep = [self.kinematics.q_dep_solution[i] for i in range(len(self.q_dep))]
        f_dep = sp.lambdify((*self.params, *self.modes, *self.q_ind), dep, modules=modules, cse=True)
        args = (*self.params, *self.modes, *self.q_all, *self.dq, *self.ddq)
        f = sp.lambdify(args, full, modules=modules, cse=True)

        zeros = (0.0,) * len(self.q_ind)

        def call(p, mode, q, dq=None, ddq=None):
            # mode: one sign, or one per solver for a description with several
            signs = tuple(mode) if isinstance(mode, (tuple, list)) else (mode,)
            qd = f_dep(*p, *signs, *q)
            return f(*p, *signs, *q, *qd, *(zeros if dq is None else dq), *(zeros if ddq is None else ddq))

        return call


@functools.lru_cache(maxsize=None)
def derive_model(mech: Mechanism) -> DerivedModel:
    kin = derive_kinematics(mech)
    dyn = derive_dynamics(mech, kin)
    base = derive_base_parameters(mech, dyn)
    ctl = derive_control_laws(dyn)
    return DerivedModel(mech, kin, dyn, base, ctl, standard_parameter_values(mech))


def fivebar_model() -> DerivedModel:
    from .mechanisms.fivebar import FIVEBAR

    return derive_model(FIVEBAR)
