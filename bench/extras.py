"""``python -m hmgen.bench.extras EXTRA ...``: install the pinned packages of
pyproject.toml's optional extras that are missing, without an editable
install of the project (the venv may be shared by several worktrees).

An extra that pyproject.toml does not define is reported and skipped, so
``make bench`` still runs (the benchmark then says which peer it left out).
Exit status 0 unless pip itself fails.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"


def missing(requirements: list[str]) -> list[str]:
    """The ``name==version`` pins of ``requirements`` not installed at that version."""
    out = []
    for req in requirements:
        name, _, version = req.partition("==")
        name = name.split("[")[0].strip()
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            have = None
        if have is None or (version and have != version.strip()):
            out.append(req)
    return out


def main(argv=None) -> int:
    extras = list(argv if argv is not None else sys.argv[1:])
    defined = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"].get("optional-dependencies", {})
    todo = []
    for extra in extras:
        if extra not in defined:
            print(f"bench.extras: pyproject.toml defines no [{extra}] extra; its rows will be skipped",
                  file=sys.stderr)
            continue
        todo += missing(defined[extra])
    if not todo:
        return 0
    print(f"bench.extras: installing {' '.join(todo)}", file=sys.stderr)
    return subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", *todo]
                          ).returncode


if __name__ == "__main__":
    raise SystemExit(main())
