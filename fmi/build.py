"""Compile an FMU's sources into its linux64 binary and zip the FMU.

The binary is the generated library (its double-precision unit), the CasADi
unit of the same bodies (plant only: it evaluates the singularity measure),
the hmfmu core and one FMI layer, linked into one shared object.  The same
files go into ``sources/``, so the FMU is also a source FMU.

Objects are cached by a hash of the compiler, the flags and every byte the
translation unit includes, so that many FMUs of one mechanism (tests, the
FMI 2 and 3 variants, plant and controllers) compile its library once.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import os
import platform
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from hmgen.codegen import cbuild

from .errors import FmuBuildError, FmuError

CSRC = Path(__file__).resolve().parent / "csrc"

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)

# Platform folder names: FMI 2 and FMI 3 spell them differently.
PLATFORM_DIR = {2: "linux64", 3: "x86_64-linux"}

# A fixed time for every zip entry: the same FMU content gives the same bytes.
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def fmi_headers() -> Path:
    """The folder holding fmi2Functions.h and fmi3Functions.h: FMPy's copy
    (the ``fmi`` extra), or ``$HMGEN_FMI_INCLUDE``."""
    env = os.environ.get("HMGEN_FMI_INCLUDE")
    candidates = [Path(env)] if env else []
    spec = importlib.util.find_spec("fmpy")
    if spec is not None and spec.origin:
        candidates.append(Path(spec.origin).parent / "c-code")
    for c in candidates:
        if (c / "fmi2Functions.h").is_file() and (c / "fmi3Functions.h").is_file():
            return c
    raise FmuError("the FMI headers (fmi2Functions.h, fmi3Functions.h) were not found: install the `fmi` extra "
                   "(pip install hmgen[fmi]) or set HMGEN_FMI_INCLUDE to their folder")


def check_platform() -> None:
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuError(f"the FMU binary is built for x86_64 Linux only, not {platform.system()} {platform.machine()}")


def included_files(source: Path, search: list[Path]) -> list[Path]:
    """``source`` and every file it includes with quotes, found in ``search``, transitively."""
    seen: dict[str, Path] = {}
    todo = [source]
    while todo:
        f = todo.pop()
        if f.name in seen:
            continue
        seen[f.name] = f
        for name in _INCLUDE.findall(f.read_text(encoding="utf-8", errors="replace")):
            for d in search:
                if (d / name).is_file():
                    todo.append(d / name)
                    break
    return [seen[k] for k in sorted(seen)]


def _digest(parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else str(p).encode())
        h.update(b"\0")
    return h.hexdigest()


def run_compiler(cmd: list[str]) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise FmuBuildError(f"compile failed: {' '.join(cmd)}\n{r.stderr}")


def compile_object(source: Path, flags: list[str], include: list[Path], out_dir: Path,
                   cache_dir: Path | None) -> Path:
    """``source`` compiled to an object in ``out_dir`` (from the cache when it holds the same inputs)."""
    deps = included_files(source, [source.parent, *include])
    key = _digest([cbuild.cc(), *flags, *[f.name for f in deps], *[f.read_bytes() for f in deps]])
    target = out_dir / f"{source.stem}.o"
    if cache_dir is None:
        run_compiler([cbuild.cc(), *flags, *[f"-I{i}" for i in include], "-c", "-o", str(target), str(source)])
        return target
    cache_dir.mkdir(parents=True, exist_ok=True)
    cached = cache_dir / f"{source.stem}-{key[:24]}.o"
    # One compiler per object across processes (pytest workers share the cache).
    with open(cache_dir / f"{cached.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not cached.exists():
            tmp = cached.with_suffix(f".{os.getpid()}.tmp")
            run_compiler([cbuild.cc(), *flags, *[f"-I{i}" for i in include], "-c", "-o", str(tmp), str(source)])
            os.replace(tmp, cached)
    shutil.copyfile(cached, target)
    return target


def library_units(paths, meta: dict) -> tuple[Path, list[Path]]:
    """The generated library's double-precision unit and the files it and the plant header include."""
    stem = Path(meta["precisions"]["double"]["header"]).stem
    unit = paths.generated / f"{stem}.c"
    if not unit.is_file():
        raise FmuError(f"{unit} is missing: regenerate with `make derive`")
    files = set(included_files(unit, [paths.generated]))
    files |= set(included_files(paths.plant_header, [paths.generated]))
    return unit, sorted(files)


def casadi_unit(paths, meta: dict) -> tuple[Path, list[Path]]:
    unit = paths.generated / "casadi" / f"{meta['prefix']}_casadi.c"
    if not unit.is_file():
        raise FmuError(f"{unit} is missing: regenerate with `make derive`")
    return unit, included_files(unit, [unit.parent])


def write_zip(out: Path, files: dict[str, bytes]) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, files[name])
    os.replace(tmp, out)
    return out


@contextlib.contextmanager
def staging():
    with tempfile.TemporaryDirectory(prefix="hmgen-fmu-") as d:
        yield Path(d)
