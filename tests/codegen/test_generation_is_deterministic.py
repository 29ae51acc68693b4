"""`make derive` is byte-for-byte reproducible and its banner says where the
code came from (and never when)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hmgen.codegen import cbuild
from tests import fresh

REPO = Path(__file__).resolve().parents[2]
MECHANISMS = list(cbuild.mechanisms())
# A fresh generation of every description costs about a minute; CI's
# `make check-generated` checks the committed folder too, before `make test`.
pytestmark = pytest.mark.slow


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_generation_is_byte_identical_across_hash_seeds(tmp_path):
    """Different hash seeds shake out any dependence on set/dict iteration
    order (the session's fresh generation runs with PYTHONHASHSEED=0)."""
    name = cbuild.default_mechanism()
    fresh.generate(tmp_path, [name], seed="4242", tree=REPO)
    assert _files(tmp_path / name) == _files(fresh.folder(name)), "two regenerations differ"


@pytest.mark.parametrize("name", MECHANISMS)
def test_committed_generated_folder_is_current(name):
    a = _files(fresh.folder(name))
    committed = _files(cbuild.paths(name).generated)
    stale = sorted(k for k in set(a) | set(committed) if a.get(k) != committed.get(k))
    assert not stale, f"{cbuild.paths(name).generated} is stale for {stale}: run `make derive`"


@pytest.mark.parametrize("name", MECHANISMS)
def test_every_generated_file_names_generator_tools_and_input_hash(name):
    for f in sorted(p for p in cbuild.paths(name).generated.iterdir() if p.is_file()):
        text = f.read_text(encoding="utf-8")
        head = text[:600] if f.suffix != ".json" else text
        assert "hmgen codegen" in head, f.name
        assert re.search(r"casadi 3\.\d+\.\d+", head) and re.search(r"sympy 1\.\d+", head), f.name
        assert re.search(r"Inputs sha256: [0-9a-f]{64}", head), f.name
        # No timestamps: nothing that looks like a date or a clock time.
        assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b|\b\d\d:\d\d:\d\d\b", text), f.name
