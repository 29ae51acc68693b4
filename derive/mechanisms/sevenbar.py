"""The industrial hybrid machine: a five-bar driven by a constant-velocity
(CV) crank and a servo crank, whose coupler joint P3 drives a slider (the
machine's output, e.g. a press ram) through a connecting rod.

Two loops (the five-bar's and the rod's), two inputs (q1: CV crank, q2:
servo crank), four dependent coordinates (q3, q4 coupler angles, q5 rod
angle, s ram position) and a prismatic output.  This is the topology of the
hybrid presses and linkages of Yu (2006)'s references [4], [7]-[9]; the
numbers in params/sevenbar.toml are ours (see that file).

Frame: O1 at the origin, O2 at (L5, 0); the ram slides on the vertical line
x = e through the ground point R = (e, 0), which need not be a pivot; s is
the ram pin's height above the x axis.  All angles are absolute, from +x;
gravity acts along -y.
"""

from __future__ import annotations

import sympy as sp

from ..mechanism import GroundPoint, Link, LoopJoint, Mechanism, Parameter, RRPDyad, RRRDyad, Slider

L1, L2, L3, L4, L5, L6 = sp.symbols("L1:7", positive=True)
e = sp.Symbol("e", real=True)
Lc1, Lc2, Lc3, Lc4, Lc6 = sp.symbols("Lc1 Lc2 Lc3 Lc4 Lc6", real=True)
m1, m2, m3, m4, m6, ms = sp.symbols("m1 m2 m3 m4 m6 ms", real=True)
I1, I2, I3, I4, I6 = sp.symbols("I1 I2 I3 I4 I6", real=True)
g = sp.Symbol("g", real=True)
q1, q2, q3, q4, q5, s = sp.symbols("q1:6 s", real=True)
sigma1, sigma2 = sp.symbols("sigma1 sigma2", real=True)


def _params() -> tuple[Parameter, ...]:
    out = [Parameter(L, "length", "m", what) for L, what in (
        (L1, "CV crank (link 1), O1 to P1"), (L2, "servo crank (link 2), O2 to P2"),
        (L3, "coupler link 3, P1 to P3"), (L4, "coupler link 4, P2 to P3"),
        (L5, "ground: O1 to O2"), (L6, "connecting rod (link 6), P3 to the ram pin S"))]
    out.append(Parameter(e, "offset", "m", "x of the ram's line of motion"))
    for i, Lc in zip((1, 2, 3, 4, 6), (Lc1, Lc2, Lc3, Lc4, Lc6)):
        out.append(Parameter(Lc, "offset", "m", f"proximal joint of link {i} to its mass centre"))
    for i, m in zip((1, 2, 3, 4, 6), (m1, m2, m3, m4, m6)):
        out.append(Parameter(m, "mass", "kg", f"mass of link {i}"))
    out.append(Parameter(ms, "mass", "kg", "mass of the ram (slider), at its pin"))
    for i, inertia in zip((1, 2, 3, 4, 6), (I1, I2, I3, I4, I6)):
        out.append(Parameter(inertia, "inertia", "kg m^2", f"moment of inertia of link {i} about its mass centre"))
    out.append(Parameter(g, "gravity", "m/s^2", "gravitational acceleration, acting along -y"))
    return tuple(out)


SEVENBAR = Mechanism(
    name="sevenbar",
    parameters=_params(),
    ground=(GroundPoint("O1", sp.Integer(0), sp.Integer(0)), GroundPoint("O2", L5, sp.Integer(0)),
            GroundPoint("R", e, sp.Integer(0))),
    links=(
        Link("link1", q1, proximal="O1", distal="P1", length=L1, com_offset=Lc1, mass=m1, inertia=I1),
        Link("link2", q2, proximal="O2", distal="P2", length=L2, com_offset=Lc2, mass=m2, inertia=I2),
        Link("link3", q3, proximal="P1", distal="P3", length=L3, com_offset=Lc3, mass=m3, inertia=I3),
        Link("link4", q4, proximal="P2", distal="P3b", length=L4, com_offset=Lc4, mass=m4, inertia=I4),
        Link("link6", q5, proximal="P3", distal="P6", length=L6, com_offset=Lc6, mass=m6, inertia=I6),
        Slider("ram", s, origin="R", direction=sp.pi / 2, pin="S", mass=ms),
    ),
    loops=(LoopJoint("P3", "P3b"), LoopJoint("P6", "S")),
    q_ind=(q1, q2),
    q_dep=(q3, q4, q5, s),
    solvers=(RRRDyad("link3", "link4"), RRPDyad("link6", "ram")),
    gravity=g,
    mode=(sigma1, sigma2),
    notes=(
        "q1 is the constant-velocity (CV) crank at O1 = (0, 0), q2 the servo crank at O2 = (L5, 0); "
        "the ram slides on the vertical line x = e, s is its pin's height.",
        "mode bit 0 (dyad links 3-4): clear = P3 left of the directed line P1 -> P2 (above it for the "
        "machine's usual branch); bit 1 (rod-ram dyad): clear = the rod points up from P3 to the ram.",
    ),
    singularity="links 3 and 4 are (nearly) aligned, or the connecting rod is (nearly) perpendicular to "
                "the ram's line",
    output="S",
)
