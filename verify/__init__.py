"""The verification gate: a compiled library against an independent reference.

verify/ is product code (``make verify`` and ``sim/`` use it; ``tests/`` is
never imported by it).  It reads a mechanism's geometry from the generated
``<prefix>_meta.json`` and shares no code with ``derive/`` or ``codegen/``
(only :mod:`codegen.cbuild`'s file names), so an error in the symbolic path
cannot reappear here.

Modules, one job each:

- :mod:`verify.expressions`: the tiny safe evaluator of geometry strings.
- :mod:`verify.machine`: meta.json ``mechanism`` + a parameter vector ->
  numbers (ground points, bodies, loops, solvers).
- :mod:`verify.reference`: the numeric model (Newton loop closure,
  constraint Jacobian, body-velocity mass matrix, complex-step Christoffel
  symbols and gravity, dynamics, controllers, standard regressor).
- :mod:`verify.parameters`: reading a parameter file, drawing random sets.
- :mod:`verify.sampling`: consistent states of the closed chain.
- :mod:`verify.library`: a ctypes view of any generated library, from its meta.
- :mod:`verify.inertia_bounds`: the one definition of d_m, d_M.
- :mod:`verify.gate`: the checks, the table and the CLI (``python -m hmgen.verify``).
- :mod:`verify.stamp`: writing the stamp that ``sim`` requires.
"""
