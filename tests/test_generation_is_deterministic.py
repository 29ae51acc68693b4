"""`make derive` is byte-for-byte reproducible and its banner says where the
code came from (and never when)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _generate(out: Path, seed: str) -> dict[str, bytes]:
    env = dict(os.environ, PYTHONHASHSEED=seed)
    subprocess.run([sys.executable, "-m", "codegen", "--out", str(out), "--quiet"], cwd=REPO, env=env, check=True)
    return {p.name: p.read_bytes() for p in sorted(out.iterdir())}


def test_generation_is_byte_identical_across_runs_and_matches_committed(tmp_path):
    # Different hash seeds shake out any dependence on set/dict iteration order.
    a = _generate(tmp_path / "a", "1")
    b = _generate(tmp_path / "b", "4242")
    assert a == b, "two regenerations differ"
    committed = {p.name: p.read_bytes() for p in sorted((REPO / "generated").iterdir())}
    stale = sorted(k for k in set(a) | set(committed) if a.get(k) != committed.get(k))
    assert not stale, f"generated/ is stale for {stale}: run `make derive`"


def test_every_generated_file_names_generator_tools_and_input_hash():
    for f in sorted((REPO / "generated").iterdir()):
        text = f.read_text(encoding="utf-8")
        head = text[:600] if f.suffix != ".json" else text
        assert "hmgen codegen" in head, f.name
        assert re.search(r"casadi 3\.\d+\.\d+", head) and re.search(r"sympy 1\.\d+", head), f.name
        assert re.search(r"Inputs sha256: [0-9a-f]{64}", head), f.name
        # No timestamps: nothing that looks like a date or a clock time.
        assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b|\b\d\d:\d\d:\d\d\b", text), f.name
