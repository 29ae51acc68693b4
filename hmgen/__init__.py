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
import importlib.abc
import importlib.util
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
# The subpackages: in a checkout the editable install maps hmgen.<name> to
# the folder <name>/ (setup.py's package_dir); a wheel has them inside.
SUBPACKAGES = ("derive", "codegen", "runtime", "sim", "ident", "design", "studies", "fmi", "verify", "crosscheck",
               "bench")
INSTALLED = (_HERE / "sim").is_dir()
"""True in an installed package, False in a repository checkout."""

ROOT = _HERE if INSTALLED else _HERE.parent
"""The folder that holds ``generated/``, ``params/``, ``sim/`` and ``build/``."""


class _SameModule(importlib.abc.Loader):
    """Loads ``derive.x`` as the module object ``hmgen.derive.x`` itself."""

    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        return importlib.import_module(self.target)

    def exec_module(self, module):
        pass  # already executed under its hmgen name


class _OneImportPath(importlib.abc.MetaPathFinder):
    """In a checkout the folders are also on sys.path under their bare names
    (``derive``, ``sim``, ...).  Imported after hmgen, a bare name resolves to
    the hmgen module, so that ``derive.mechanism.Slider`` and
    ``hmgen.derive.mechanism.Slider`` are one class, not two copies."""

    def find_spec(self, fullname, path=None, target=None):
        top, _, rest = fullname.partition(".")
        if top == "hmgen" and rest in SUBPACKAGES:
            # hmgen.<name> is the folder <name>/ beside this hmgen/ (so that a
            # copied tree, as the mutation tools make, imports its own folders)
            init = ROOT / rest / "__init__.py"
            if init.is_file():
                return importlib.util.spec_from_file_location(fullname, init,
                                                              submodule_search_locations=[str(init.parent)])
            return None
        if top not in SUBPACKAGES:
            return None
        return importlib.util.spec_from_loader(fullname, _SameModule("hmgen." + fullname))


if not INSTALLED and not any(isinstance(f, _OneImportPath) for f in sys.meta_path):
    sys.meta_path.insert(0, _OneImportPath())

# name -> (module, attribute): the public API, loaded lazily.
_EXPORTS = {
    "Library": ("hmgen.runtime.binding", "Library"),
    "library": ("hmgen.runtime.binding", "library"),
    "HmgenError": ("hmgen.runtime.errors", "HmgenError"),
    "load_params": ("hmgen.runtime.params", "load_params"),
    "param_names": ("hmgen.runtime.params", "param_names"),
    "load_scenario": ("hmgen.sim.scenario", "load_scenario"),
    "open_loop": ("hmgen.sim.run", "open_loop"),
    "simulate": ("hmgen.sim.run", "simulate"),
    "run_scenario": ("hmgen.sim.run", "run"),
    "read_measurements": ("hmgen.ident.identification.data", "read_csv"),
    "identify": ("hmgen.ident.identification.pipeline", "identify"),
    "run_sweep": ("hmgen.studies.sweep", "run_sweep"),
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
    """A file the package ships (``params/table1.toml``, ``generated/fivebar/fivebar.h``, ...)."""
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
