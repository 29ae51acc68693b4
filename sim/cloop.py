"""The C simulation loop as sim uses it: the driver itself is
:mod:`hmgen.runtime.cloop` (the loop's ctypes door sits in the runtime with
the other C bindings, so that bench can load it without sim).  sim's
modules, the design and study tools and the tests name it here.
"""

from __future__ import annotations

from hmgen.runtime.cloop import (  # noqa: F401  (this module's API)
    ADAPTIVE,
    COMPUTED_TORQUE,
    CSRC,
    CSTD,
    HMSIM_ERR_CONFIG,
    HMSIM_ERR_NONFINITE_STATE,
    INTEGRATORS,
    MAX_SINES,
    REPO,
    SLIDING_MODE,
    SOURCES,
    HmsimLoad,
    Loop,
    Run,
    Structs,
    actuation_struct,
    build_library,
    controller_struct,
    default_loop,
    library_is_stale,
    load_struct,
    structs,
    trajectory_struct,
)
