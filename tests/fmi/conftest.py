"""FMUs built once per test session (per pytest worker), from objects
compiled once per session (shared by the workers)."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("fmpy")

from hmgen.fmi import build_fmu  # noqa: E402


@pytest.fixture(scope="session")
def object_cache(tmp_path_factory):
    # The workers' common parent: a mechanism's library compiles once per run.
    return tmp_path_factory.getbasetemp().parent / "hmgen-fmi-objects"


@pytest.fixture(scope="session")
def fmu(tmp_path_factory, object_cache):
    """``fmu(mechanism, **build_fmu options)`` -> path of that FMU (built on first use)."""
    built: dict[str, object] = {}
    root = tmp_path_factory.mktemp("fmus")

    def get(mechanism: str, **kw):
        key = json.dumps([mechanism, sorted(kw.items())], default=str)
        if key not in built:
            out = root / f"{len(built):03d}_{mechanism}.fmu"
            built[key] = build_fmu(mechanism, out, cache_dir=object_cache, **kw)
        return built[key]

    return get
