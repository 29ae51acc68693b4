"""FMI export: any registered mechanism as a Functional Mock-up Unit.

``build_fmu`` writes a plant FMU (Model Exchange and/or Co-Simulation) or a
controller FMU (Co-Simulation, sampled) with the generated C sources and a
compiled linux64 binary; ``hmgen fmu`` is its command line (docs/fmi.md).
"""

from .errors import FmuBuildError, FmuError
from .fmu import build_fmu

__all__ = ["build_fmu", "FmuError", "FmuBuildError"]
