"""A slider-crank: crank (link1, actuated) and connecting rod (link2) hinged
in series, the rod's tip pinned to a block sliding on the x axis - the
prismatic joint the seven-bar hybrid machines of Yu (2006)'s references add
to a linkage."""

from __future__ import annotations

import sympy as sp

from ..mechanism import GroundPoint, Link, LoopJoint, Mechanism, Parameter, RRPDyad, Slider

grav = sp.Symbol("grav", real=True)
mode = sp.Symbol("s", real=True)
r, ell, lr1, lr2, mr1, mr2, ms, ir1, ir2 = sp.symbols("r ell lr1 lr2 mr1 mr2 ms ir1 ir2", real=True)
u1, u2, xs = sp.symbols("u1 u2 xs", real=True)

SLIDER_CRANK = Mechanism(
    name="slidercrank",
    parameters=tuple(Parameter(s, role, unit, what) for s, role, unit, what in (
        (r, "length", "m", "crank length"), (ell, "length", "m", "connecting-rod length"),
        (lr1, "offset", "m", "crank pivot to its mass centre"), (lr2, "offset", "m", "crank pin to rod mass centre"),
        (mr1, "mass", "kg", "crank mass"), (mr2, "mass", "kg", "rod mass"), (ms, "mass", "kg", "slider mass"),
        (ir1, "inertia", "kg m^2", "crank inertia about its mass centre"),
        (ir2, "inertia", "kg m^2", "rod inertia about its mass centre"),
        (grav, "gravity", "m/s^2", "gravitational acceleration, along -y"))),
    ground=(GroundPoint("O", sp.Integer(0), sp.Integer(0)),),
    links=(
        Link("link1", u1, "O", "P1", r, lr1, mr1, ir1),
        Link("link2", u2, "P1", "P2", ell, lr2, mr2, ir2),
        Slider("slider", xs, origin="O", direction=sp.Integer(0), pin="S", mass=ms),
    ),
    loops=(LoopJoint("P2", "S"),),
    q_ind=(u1,),
    q_dep=(u2, xs),
    solvers=(RRPDyad("link2", "slider"),),
    gravity=grav,
    mode=mode,
    notes=("The slider moves on the x axis through the crank pivot; mode +1: the rod points towards +x.",),
    singularity="the connecting rod is perpendicular to the slider's line",
    output="S",
)
