"""The input files hmgen ships, by name: scenarios, parameter sets, design
specs and sweeps.  Every tool resolves its file arguments through
:func:`resolve`, so ``hmgen design fivebar_dwell``, ``--params table1`` and
``--params params/table1.toml`` work from any folder, in a checkout and in
an installed package alike.
"""

from __future__ import annotations

from pathlib import Path

#: Where each kind of input lives, relative to the package root.
FOLDERS = {
    "scenario": "sim/scenarios",
    "params": "params",
    "spec": "design/specs",
    "sweep": "studies/sweeps",
}


def _root() -> Path:
    import hmgen

    return Path(hmgen.ROOT)


def packaged(kind: str) -> dict[str, Path]:
    """The packaged inputs of ``kind`` (a key of :data:`FOLDERS`), by name."""
    return {p.stem: p for p in sorted((_root() / FOLDERS[kind]).glob("*.toml"))}


def resolve(name_or_path: str | Path, kind: str) -> Path:
    """An existing file as given; else the packaged file of that name
    (``table1``, ``table1.toml``) or at that package-relative path
    (``params/table1.toml``); else the argument unchanged, for the tool to
    report as missing."""
    p = Path(name_or_path)
    if p.exists():
        return p
    text = str(name_or_path)
    known = packaged(kind)
    stem = text[:-5] if text.endswith(".toml") else text
    if stem in known:
        return known[stem]
    if not p.is_absolute():
        inside = _root() / p
        if inside.is_file():
            return inside
    return p


def known_names(kind: str) -> str:
    """``"a, b, c"``: the packaged names of ``kind``, for an error message."""
    return ", ".join(packaged(kind)) or "none"


def arg_type(kind: str):
    """An argparse ``type=`` that resolves a packaged name of ``kind`` to its path (as a str)."""

    def convert(value: str) -> str:
        return str(resolve(value, kind))

    convert.__name__ = f"{kind} file"
    return convert
