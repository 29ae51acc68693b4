"""hmgen: verified, embeddable C for the dynamics of hybrid machines.

One namespace for the toolchain.  In the repository the subpackages are the
top-level folders the design card names (``derive/``, ``codegen/``,
``generated/``, ``sim/``, ``verify/``); an installed wheel carries the same
tree inside this package.  Either way they import as ``hmgen.sim``,
``hmgen.verify`` and so on, and the data folders (``generated/``,
``params/``, ``build/``) sit where the code expects them, next to the
subpackages.

Importing ``hmgen`` is cheap: the public names below load their modules on
first use, so ``hmgen --help`` and the build helpers need only the standard
library.

    >>> import hmgen
    >>> lib = hmgen.library("fivebar")             # the verified C, via ctypes
    >>> p = hmgen.load_params(hmgen.data_path("params/table1.toml"))
"""

from __future__ import annotations

import importlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
# In a checkout the subpackages are this folder's siblings; let the package
# find them there (an installed wheel has them inside this folder instead).
if not (_HERE / "sim").is_dir() and (_HERE.parent / "sim" / "__init__.py").is_file():
    __path__.append(str(_HERE.parent))
ROOT = Path(__path__[-1])
"""The folder that holds ``generated/``, ``params/``, ``sim/`` and ``build/``."""

INSTALLED = ROOT == _HERE
"""True in an installed package, False in a repository checkout."""

# name -> (module, attribute): the public API, loaded lazily.
_EXPORTS = {
    "Library": ("hmgen.sim.binding", "Library"),
    "library": ("hmgen.sim.binding", "library"),
    "HmgenError": ("hmgen.sim.errors", "HmgenError"),
    "load_params": ("hmgen.sim.params", "load_params"),
    "param_names": ("hmgen.sim.params", "param_names"),
    "load_scenario": ("hmgen.sim.scenario", "load_scenario"),
    "open_loop": ("hmgen.sim.run", "open_loop"),
    "simulate": ("hmgen.sim.run", "simulate"),
    "run_scenario": ("hmgen.sim.run", "run"),
    "read_measurements": ("hmgen.sim.identification.data", "read_csv"),
    "identify": ("hmgen.sim.identification.pipeline", "identify"),
    "run_sweep": ("hmgen.sim.sweep", "run_sweep"),
    "mechanisms": ("hmgen.codegen.cbuild", "mechanisms"),
    "paths": ("hmgen.codegen.cbuild", "paths"),
}

__all__ = sorted([*_EXPORTS, "__version__", "ROOT", "INSTALLED", "data_path", "scenario_path", "scenarios"])


def _version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version
        try:
            return version("hmgen")
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    # A checkout that was never installed: the one declaration, pyproject.toml.
    import tomllib
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]


def data_path(relative: str | Path) -> Path:
    """A file the package ships (``params/table1.toml``, ``generated/fivebar.h``, ...)."""
    p = ROOT / relative
    if not p.exists():
        raise FileNotFoundError(f"hmgen ships no {relative} (looked in {ROOT})")
    return p


def scenarios() -> dict[str, Path]:
    """The packaged scenarios, by name (``paper``, ``fourbar``, ...)."""
    return {p.stem: p for p in sorted((ROOT / "sim" / "scenarios").glob("*.toml"))}


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file: an existing path as given, else a packaged scenario's name."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    known = scenarios()
    if str(name_or_path) in known:
        return known[str(name_or_path)]
    raise FileNotFoundError(f"no scenario file {name_or_path!r}, and no packaged scenario of that name "
                            f"(packaged: {', '.join(known)})")


def __getattr__(name: str):
    if name == "__version__":
        v = _version()
        globals()["__version__"] = v
        return v
    if name in _EXPORTS:
        mod, attr = _EXPORTS[name]
        value = getattr(importlib.import_module(mod), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hmgen' has no attribute {name!r}")


def __dir__():
    return __all__
