"""Exception hierarchy shared by the Python side of hmgen.

Every status the C library can return maps to exactly one subclass, so a
caller can catch the class of fault it knows how to handle (for example a
controller that backs off on :class:`SingularConfigurationError`) and let the
rest propagate.
"""

from __future__ import annotations


class HmgenError(Exception):
    """Base class of every error raised by hmgen's Python layer."""


class InvalidParametersError(HmgenError, ValueError):
    """A parameter set (file or array) breaks a rule: missing, unknown,
    non-finite, a non-positive length, a negative mass or inertia."""


class InvalidScenarioError(HmgenError, ValueError):
    """A scenario file breaks a rule; the message names the key."""


class UnverifiedLibraryError(HmgenError, RuntimeError):
    """The compiled library has no verification stamp, or the stamp does not
    match the generated sources it was built from."""


class LibraryStatusError(HmgenError, RuntimeError):
    """The C library returned a non-OK status.

    Attributes
    ----------
    status : int
        The negative status code returned by the C function.
    function : str
        Name of the C function that returned it.
    inputs : dict
        The offending inputs, by argument name, for the error message.
    """

    def __init__(self, status: int, function: str, message: str, inputs: dict | None = None):
        self.status = status
        self.function = function
        self.inputs = dict(inputs or {})
        detail = ", ".join(f"{k}={_fmt(v)}" for k, v in self.inputs.items())
        super().__init__(f"{function} returned {status} ({message})" + (f" for {detail}" if detail else ""))


class NullPointerError(LibraryStatusError):
    pass


class NonFiniteInputError(LibraryStatusError, ValueError):
    pass


class InvalidParametersStatus(LibraryStatusError, InvalidParametersError):
    pass


class InvalidModeError(LibraryStatusError, ValueError):
    pass


class ModeArgumentError(InvalidModeError, TypeError):
    """A Python call passed an assembly mode that is not an exact int from
    the mechanism's set (meta.json ``modes`` -> ``values``): a float, a
    string, a bool, or an int outside the set.  Raised before the C is
    called (``int()`` would take 1.9 and '1' as 1, ctypes 2**32 + 1 as 1),
    with the status the C gives an out-of-set mode, so a caller that
    catches :class:`InvalidModeError` catches it too.

    Attributes
    ----------
    value : object
        What was passed.
    allowed : tuple of int
        The mechanism's modes.
    """

    def __init__(self, status: int, function: str, message: str, value, allowed):
        self.value = value
        self.allowed = tuple(int(a) for a in allowed)
        signed = min(self.allowed) < 0
        listed = ", ".join(f"{a:+d}" if signed else str(a) for a in self.allowed)
        super().__init__(status, function, message, {"mode": value})
        # the C was not called: say so rather than "<function> returned <status>"
        self.args = (f"{function}: mode={value!r} ({type(value).__name__}) is not one of {listed} (an exact int); "
                     f"{message} (status {status}, refused before the call)",)


class NotAssembledError(LibraryStatusError):
    """The loop cannot close at this configuration (|P1P2| outside
    [|L3 - L4|, L3 + L4])."""


class SingularConfigurationError(LibraryStatusError):
    """Links 3 and 4 are (nearly) aligned: the dependent-coordinate Jacobian
    A34 is singular to within the library's threshold."""


class SingularInertiaError(LibraryStatusError):
    """The mass matrix is not numerically positive definite (degenerate
    parameters), so forward dynamics has no unique answer."""


class NonFiniteOutputError(LibraryStatusError):
    pass


class InvalidGainError(LibraryStatusError, ValueError):
    pass


class UnreachableTargetError(LibraryStatusError, ValueError):
    """Inverse kinematics: a proximal dyad cannot close on the target."""


class SimulationFault(HmgenError, RuntimeError):
    """A closed-loop simulation stopped early.

    Attributes
    ----------
    status : int
        C status that stopped the run.
    time : float
        Simulation time [s] of the failing step.
    step : int
        Index of the failing step.
    state : list of float
        [q_1 .. q_nq, dq_1 .. dq_nq] at the start of the failing step (any
        nq; empty when the fault came before the first step).
    units : sequence of str, optional
        The unit of each coordinate q_i (``"rad"`` or ``"m"``, from the
        meta's coordinate records); the message prints ``rad`` when absent.
    """

    def __init__(self, status: int, message: str, time: float, step: int, state, units=None):
        self.status = status
        self.time = time
        self.step = step
        self.state = [float(x) for x in state]
        super().__init__(
            f"simulation stopped at t={time:.6g} s (step {step}): status {status} ({message})"
            + _state_text(self.state, units)
        )


def _state_text(state: list, units=None) -> str:
    """``; state q=(..) rad, dq=(..) rad/s`` for a state of any even length, "" for none."""
    if not state:
        return ""
    if len(state) % 2:
        return "; state (" + ", ".join(f"{x:.6g}" for x in state) + ")"
    nq = len(state) // 2
    units = list(units) if units is not None and len(units) == nq else None

    def part(values, suffix):
        if units is None or len(set(units)) == 1:
            u = (units[0] if units else "rad") + suffix
            return "(" + ", ".join(f"{x:.6g}" for x in values) + f") {u}"
        return "(" + ", ".join(f"{x:.6g} {u}{suffix}" for x, u in zip(values, units)) + ")"

    return f"; state q={part(state[:nq], '')}, dq={part(state[nq:], '/s')}"


def _fmt(v) -> str:
    try:
        import numpy as np

        arr = np.asarray(v, dtype=float)
        if arr.ndim == 0:
            return f"{float(arr):.6g}"
        return "[" + ", ".join(f"{x:.6g}" for x in arr.ravel()) + "]"
    except Exception:  # noqa: BLE001 - formatting must never mask the real error
        return repr(v)


class OutputDirectoryError(HmgenError, OSError):
    """``--out`` cannot take a run: it is a file, holds someone else's files,
    or its folder cannot be written; or writing the outputs failed (then
    ``--out`` keeps what it held before)."""


class InsufficientMemoryError(HmgenError, MemoryError):
    """A scenario's trajectories would not fit in the memory available; the
    message names the key to change and the size."""


class OutputWriteError(OutputDirectoryError):
    """Writing a run's outputs failed part-way; nothing was put in place."""
