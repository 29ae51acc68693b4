"""Declarative description of a planar closed-chain mechanism.

A mechanism is described, not programmed: ground points, rigid links (each
hinged at a proximal point and carrying a named distal point), the joints
that close loops, which coordinates are independent (actuated) and which are
dependent, and an ordered list of closed-form solvers ("dyads") that express
the dependent coordinates in terms of the independent ones.  The general code
in :mod:`derive.kinematics`, :mod:`derive.lagrangian` and
:mod:`derive.base_parameters` works from this description alone, so another
hybrid machine (a seven-bar with a slider, say) is a new description plus, if
it needs one, a new dyad solver - not a new derivation.

Only SymPy objects live here; nothing knows about CasADi, C or files.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp


class MechanismError(ValueError):
    """The description is inconsistent (unknown point, coordinate used twice...)."""


@dataclass(frozen=True)
class Parameter:
    """One scalar constant of the mechanism.

    ``role`` drives input validation in the generated C: ``length`` must be
    > 0, ``offset`` (a mass-centre distance, which may be negative) finite,
    ``mass`` and ``inertia`` >= 0, ``gravity`` finite.
    """

    symbol: sp.Symbol
    role: str
    unit: str
    description: str

    def __post_init__(self):
        if self.role not in ("length", "offset", "mass", "inertia", "gravity"):
            raise MechanismError(f"parameter {self.symbol}: unknown role {self.role!r}")


@dataclass(frozen=True)
class GroundPoint:
    """A point fixed to the frame, at ``(x, y)`` (expressions in parameters)."""

    name: str
    x: sp.Expr
    y: sp.Expr


@dataclass(frozen=True)
class Link:
    """A rigid link hinged at ``proximal`` and rotating with ``angle``.

    The link's distal point ``distal`` lies at distance ``length`` along its
    axis; its mass centre at distance ``com_offset`` along the same axis.
    ``inertia`` is the moment of inertia about the mass centre.
    """

    name: str
    angle: sp.Symbol
    proximal: str
    distal: str
    length: sp.Expr
    com_offset: sp.Expr
    mass: sp.Expr
    inertia: sp.Expr

    @property
    def coordinate(self) -> sp.Symbol:
        return self.angle


@dataclass(frozen=True)
class Slider:
    """A block sliding along a fixed line (a prismatic joint to the frame).

    The line passes through ground point ``origin`` at the constant angle
    ``direction``; the coordinate ``displacement`` [m] is the block's
    position along it.  The block carries the point ``pin`` (where a link
    is hinged to it), and its mass centre is at the pin; it does not
    rotate, so it has a mass and no inertia parameter.
    """

    name: str
    displacement: sp.Symbol
    origin: str
    direction: sp.Expr
    pin: str
    mass: sp.Expr

    @property
    def coordinate(self) -> sp.Symbol:
        return self.displacement

    @property
    def proximal(self) -> str:
        return self.origin

    @property
    def distal(self) -> str:
        return self.pin


@dataclass(frozen=True)
class LoopJoint:
    """A revolute joint that closes a loop: point ``a`` of one branch is
    pinned to point ``b`` of the other.  Gives two holonomic constraints
    (x and y of ``a - b``)."""

    a: str
    b: str


@dataclass(frozen=True)
class RRRDyad:
    """Closed-form solver for two links meeting at a revolute joint.

    ``link_a`` and ``link_b`` start at points whose positions are already
    known and meet at their distal points.  ``mode`` selects the branch:
    +1 puts the meeting joint to the left of the directed line from the
    proximal point of ``link_a`` to the proximal point of ``link_b``.
    """

    link_a: str
    link_b: str


@dataclass(frozen=True)
class RRPDyad:
    """Closed-form solver for a link whose distal point slides on a line.

    ``link`` starts at a point whose position is already known; its distal
    point is pinned to ``slider``.  Solves the link angle and the slider
    displacement.  ``mode`` +1 is the branch where the link points along
    the slider's direction (cos(angle - direction) > 0).
    """

    link: str
    slider: str


@dataclass(frozen=True)
class Mechanism:
    """A complete planar mechanism description.

    Attributes
    ----------
    name : str
        C identifier prefix of the generated library.
    parameters : tuple of Parameter
        Every constant, in the order of the generated flat parameter array.
    ground : tuple of GroundPoint
    links : tuple of Link or Slider
        Listed so that each link's proximal point is a ground point or the
        distal point of an earlier link (tree order once loops are cut); a
        slider's origin is a ground point.
    loops : tuple of LoopJoint
    q_ind, q_dep : tuple of Symbol
        Independent (actuated) and dependent coordinates.
    solvers : tuple
        Closed-form solvers, in the order they must run.
    gravity : Symbol
        Gravitational acceleration; gravity acts along -y.
    mode : Symbol or tuple of Symbol
        Assembly-mode sign(s), each +1 or -1: one symbol shared by every
        solver, or one per solver (in solver order), so that each dyad's
        branch is chosen independently (2^k branches for k dyads).
    output : str, optional
        The point whose motion is the machine's output (the tool, the
        slider's pin): the library exports its kinematics and the
        generalized force of a force applied there.
    notes : tuple of str
        Conventions a user of the generated library must know (frame, mode).
    singularity : str
        What a singular configuration means physically, for messages.
    """

    name: str
    parameters: tuple[Parameter, ...]
    ground: tuple[GroundPoint, ...]
    links: tuple[Link | Slider, ...]
    loops: tuple[LoopJoint, ...]
    q_ind: tuple[sp.Symbol, ...]
    q_dep: tuple[sp.Symbol, ...]
    solvers: tuple[RRRDyad | RRPDyad, ...]
    gravity: sp.Symbol
    mode: sp.Symbol | tuple[sp.Symbol, ...]
    notes: tuple[str, ...] = field(default=())
    singularity: str = "the dependent-coordinate Jacobian is (nearly) singular"
    output: str | None = None

    def __post_init__(self):
        if isinstance(self.mode, tuple) and len(self.mode) != len(self.solvers):
            raise MechanismError(f"{self.name}: {len(self.mode)} mode signs for {len(self.solvers)} solvers; "
                                 "give one shared symbol or one per solver")
        names = [g.name for g in self.ground] + [ln.distal for ln in self.links]
        if len(set(names)) != len(names):
            raise MechanismError(f"{self.name}: point names are not unique: {names}")
        ground = {g.name for g in self.ground}
        known = set(ground)
        for ln in self.links:
            if isinstance(ln, Slider) and ln.origin not in ground:
                raise MechanismError(f"{self.name}: slider {ln.name} must slide on a line through a ground point, "
                                     f"not {ln.origin!r}")
            if ln.proximal not in known:
                raise MechanismError(
                    f"{self.name}: link {ln.name} starts at {ln.proximal!r}, which is neither a ground point "
                    "nor the distal point of an earlier link")
            known.add(ln.distal)
        coords = [ln.coordinate for ln in self.links]
        if set(coords) != set(self.q_ind) | set(self.q_dep) or len(coords) != len(set(coords)):
            raise MechanismError(f"{self.name}: body coordinates {coords} must be exactly q_ind + q_dep")
        if 2 * len(self.loops) != len(self.q_dep):
            raise MechanismError(f"{self.name}: {len(self.loops)} loop joints give {2 * len(self.loops)} "
                                 f"constraints for {len(self.q_dep)} dependent coordinates")
        for lp in self.loops:
            for pt in (lp.a, lp.b):
                if pt not in known:
                    raise MechanismError(f"{self.name}: loop joint names unknown point {pt!r}")
        if self.output is not None and self.output not in known:
            raise MechanismError(f"{self.name}: output point {self.output!r} is not a point of the mechanism")

    # Convenience look-ups -------------------------------------------------
    def link(self, name: str) -> Link | Slider:
        for ln in self.links:
            if ln.name == name:
                return ln
        raise MechanismError(f"{self.name}: no link named {name!r}")

    def link_ending_at(self, point: str) -> Link | Slider | None:
        for ln in self.links:
            if ln.distal == point:
                return ln
        return None

    @property
    def mode_symbols(self) -> tuple[sp.Symbol, ...]:
        """The independent assembly-mode signs (1, or one per solver)."""
        return self.mode if isinstance(self.mode, tuple) else (self.mode,)

    def solver_mode(self, index: int) -> sp.Symbol:
        """The sign that selects solver ``index``'s branch."""
        modes = self.mode_symbols
        return modes[index] if len(modes) > 1 else modes[0]

    @property
    def parameter_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.parameters)
