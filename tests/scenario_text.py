"""The paper's scenario as text or a parsed document, with absolute model
paths, for tests that write edited copies elsewhere (test helper)."""

from __future__ import annotations

import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCENARIO = REPO / "sim" / "scenarios" / "paper.toml"
PARAMS = REPO / "params"


def paper_doc() -> dict:
    """paper.toml parsed, with model paths made absolute (for edited copies)."""
    with open(SCENARIO, "rb") as fh:
        doc = tomllib.load(fh)
    doc["models"] = {k: str((SCENARIO.parent / v).resolve()) for k, v in doc["models"].items()}
    return doc


def paper_text(horizon: float | None = None) -> str:
    """paper.toml's text with absolute model paths and, optionally, a shorter horizon."""
    text = SCENARIO.read_text(encoding="utf-8").replace('"../../params/', f'"{PARAMS}/')
    if horizon is not None:
        text = text.replace("horizon = 10.0 ", f"horizon = {horizon!r} ")
    return text
