"""The paper's hybrid machine: a planar five-bar driven at joints 1 and 2.

Frame: joint 1 at the origin, joint 2 at (L5, 0) (link 5 is the ground).
Link 1 (servo) and link 2 (constant-velocity motor) are cranks; links 3 and
4 are the coupler pair meeting at joint P3.  All angles are absolute, from
the +x axis; gravity acts along -y.
"""

from __future__ import annotations

import sympy as sp

from ..mechanism import GroundPoint, Link, LoopJoint, Mechanism, Parameter, RRRDyad

# Link lengths are positive by definition; declaring it lets SymPy reduce
# sqrt(L**2) to L in the singularity measure.
L1, L2, L3, L4, L5 = sp.symbols("L1:6", positive=True)
Lc1, Lc2, Lc3, Lc4 = sp.symbols("Lc1:5", real=True)
m1, m2, m3, m4 = sp.symbols("m1:5", real=True)
I1, I2, I3, I4 = sp.symbols("I1:5", real=True)
g = sp.Symbol("g", real=True)
q1, q2, q3, q4 = sp.symbols("q1:5", real=True)
sigma = sp.Symbol("sigma", real=True)


def _params() -> tuple[Parameter, ...]:
    out = []
    for i, s in enumerate((L1, L2, L3, L4, L5), start=1):
        what = "ground link: joint 1 to joint 2" if i == 5 else f"length of link {i}, joint to joint"
        out.append(Parameter(s, "length", "m", what))
    for i, s in enumerate((Lc1, Lc2, Lc3, Lc4), start=1):
        out.append(Parameter(s, "offset", "m", f"proximal joint of link {i} to its mass centre"))
    for i, s in enumerate((m1, m2, m3, m4), start=1):
        out.append(Parameter(s, "mass", "kg", f"mass of link {i}"))
    for i, s in enumerate((I1, I2, I3, I4), start=1):
        out.append(Parameter(s, "inertia", "kg m^2", f"moment of inertia of link {i} about its mass centre"))
    out.append(Parameter(g, "gravity", "m/s^2", "gravitational acceleration, acting along -y"))
    return tuple(out)


FIVEBAR = Mechanism(
    name="fivebar",
    parameters=_params(),
    ground=(GroundPoint("O1", sp.Integer(0), sp.Integer(0)), GroundPoint("O2", L5, sp.Integer(0))),
    links=(
        Link("link1", q1, proximal="O1", distal="P1", length=L1, com_offset=Lc1, mass=m1, inertia=I1),
        Link("link2", q2, proximal="O2", distal="P2", length=L2, com_offset=Lc2, mass=m2, inertia=I2),
        Link("link3", q3, proximal="P1", distal="P3", length=L3, com_offset=Lc3, mass=m3, inertia=I3),
        Link("link4", q4, proximal="P2", distal="P3b", length=L4, com_offset=Lc4, mass=m4, inertia=I4),
    ),
    loops=(LoopJoint("P3", "P3b"),),
    q_ind=(q1, q2),
    q_dep=(q3, q4),
    solvers=(RRRDyad("link3", "link4"),),
    gravity=g,
    mode=sigma,
    notes=(
        "Joint 1 is at the origin, joint 2 at (L5, 0); link i has absolute angle qi.",
        "mode +1: joint P3 lies to the left of the directed line P1 -> P2 "
        "(for Table 1 at q1 = pi/8, q2 = 0 it is above the x axis: the paper's branch)",
        "The singularity measure is |det A34| / (L3 L4) = |sin(q4 - q3)|.",
    ),
    singularity="links 3 and 4 are (nearly) aligned",
    output="P3",
)
