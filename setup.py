"""Packaging: the repository's folders installed as one namespace, ``hmgen``.

The folders stay where the design card puts them (``derive/``, ``codegen/``,
``generated/``, ``sim/``, ``verify/``, ...); ``package_dir`` maps each under
``hmgen`` so that nothing generic lands in site-packages.  The data the code
reads (``generated/``, ``params/``, scenarios, C sources, templates) travels
inside the package, in the same relative places as in the checkout.

Building a wheel compiles the generated C and runs the verification gate
(``hmgen/_build.py``), so the wheel carries the shared libraries and their
stamps: installing the wheel needs no compiler; building it (``pip install
.`` from source) needs a C compiler and libm.
"""

import os
import subprocess
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

try:
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:  # setuptools < 70.1
    from wheel.bdist_wheel import bdist_wheel

HERE = Path(__file__).resolve().parent
CODE = ["derive", "codegen", "runtime", "sim", "ident", "design", "studies", "fmi", "verify", "crosscheck", "bench"]  # Python packages
DATA = ["generated", "params"]  # folders the code reads, shipped whole
DATA_FILES = ["*.toml", "*.md", "*.c", "*.h", "*.inc", "*.json", "*.jinja", "*.casadi", "*.txt", "*.in"]


def _packages():
    packages, package_dir, package_data = ["hmgen"], {"hmgen": "hmgen"}, {}
    for top in CODE + DATA:
        for d in sorted([HERE / top, *(p for p in (HERE / top).rglob("*") if p.is_dir())]):
            rel = d.relative_to(HERE)
            if "__pycache__" in rel.parts:
                continue
            if top in CODE and not (d / "__init__.py").is_file() and not any(d.glob("*.*")):
                continue
            name = "hmgen." + ".".join(rel.parts)
            packages.append(name)
            package_dir[name] = str(rel)
            package_data[name] = DATA_FILES
    return packages, package_dir, package_data


class build_py_and_c(build_py):
    """Copy the package, then compile and verify its C inside the copy."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # a checkout builds with make
        # Keep the build environment's path (pip's isolated env lives on it).
        path = [os.path.abspath(self.build_lib), *filter(None, [os.environ.get("PYTHONPATH")])]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
        # Run outside the source tree so that hmgen resolves to the copy.
        subprocess.run([sys.executable, "-m", "hmgen._build"], env=env, cwd=self.build_lib, check=True)


class BinaryDistribution(Distribution):
    """Shared libraries inside: install to platlib, and tag the wheel by platform."""

    def has_ext_modules(self):
        return True


class platform_wheel(bdist_wheel):
    """The wheel holds shared libraries, not Python extensions: py3-none-<platform>."""

    def finalize_options(self):
        super().finalize_options()
        self.root_is_pure = False

    def get_tag(self):
        _, _, plat = super().get_tag()
        return "py3", "none", plat


packages, package_dir, package_data = _packages()
setup(packages=packages, package_dir=package_dir, package_data=package_data, distclass=BinaryDistribution,
      cmdclass={"build_py": build_py_and_c, "bdist_wheel": platform_wheel})
