"""A four-bar linkage: crank (link1, actuated), rocker (link2) and coupler
(link3).  Not a hybrid machine; it is here to show that the derivation is
general code fed a description (tests/derive/test_mechanism_description_is_general.py)."""

from __future__ import annotations

import sympy as sp

from ..mechanism import GroundPoint, Link, LoopJoint, Mechanism, Parameter, RRRDyad

a, b, c, d = sp.symbols("a b c d", positive=True)   # crank, rocker, coupler, ground
lc1, lc2, lc3 = sp.symbols("lc1:4", real=True)
n1, n2, n3 = sp.symbols("n1:4", real=True)          # masses
j1, j2, j3 = sp.symbols("j1:4", real=True)          # inertias about the mass centre
grav = sp.Symbol("grav", real=True)
t1, t2, t3 = sp.symbols("t1:4", real=True)
mode = sp.Symbol("s", real=True)

FOURBAR = Mechanism(
    name="fourbar",
    parameters=tuple(Parameter(s, r, u, "") for s, r, u in (
        (a, "length", "m"), (b, "length", "m"), (c, "length", "m"), (d, "length", "m"),
        (lc1, "offset", "m"), (lc2, "offset", "m"), (lc3, "offset", "m"),
        (n1, "mass", "kg"), (n2, "mass", "kg"), (n3, "mass", "kg"),
        (j1, "inertia", "kg m^2"), (j2, "inertia", "kg m^2"), (j3, "inertia", "kg m^2"),
        (grav, "gravity", "m/s^2"))),
    ground=(GroundPoint("A", sp.Integer(0), sp.Integer(0)), GroundPoint("B", d, sp.Integer(0))),
    links=(
        Link("link1", t1, "A", "P1", a, lc1, n1, j1),
        Link("link2", t2, "B", "P2", b, lc2, n2, j2),
        Link("link3", t3, "P1", "P3", c, lc3, n3, j3),
    ),
    loops=(LoopJoint("P3", "P2"),),
    q_ind=(t1,),
    q_dep=(t3, t2),
    solvers=(RRRDyad("link3", "link2"),),
    gravity=grav,
    mode=mode,
    singularity="the coupler and the rocker are (nearly) aligned",
    output="P3",
)

