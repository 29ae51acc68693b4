"""Shared fixtures: gate-verified libraries and consistent states of the chain.

A test that needs a library gets one the gate has passed.  Where `make`
has built and gated it already (build/lib<p>.so newer than every generated
source, and build/<p>.verified.json made for exactly these sources), that
build is used as it is: compiling and gating every mechanism again costs
minutes of the suite.  Otherwise :func:`verified` copies the generated
sources into a session temp folder, compiles them, runs the gate on the
copy (in process) and hands back the paths, stamp included.  Either way
nothing is written to build/ and no stamp is ever written without the gate.
``HMGEN_TEST_OWN_BUILD=1`` always takes the second way.

Every state handed to a dynamics test satisfies the loop closure: the
fixture solves the loop (with the library when it is the object under test,
else with the reference) and asserts the residual is at round-off.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.stale import is_stale
from tests.approx import assert_approx
from hmgen.verify import parameters as VP
from hmgen.verify.gate import parameter_sets as _parameter_sets
from hmgen.verify.library import load_meta
from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states

REPO = Path(__file__).resolve().parent.parent
PARAMS = REPO / "params"
EPS = np.finfo(float).eps
MECHANISMS = tuple(cbuild.mechanisms())
DEFAULT = cbuild.default_mechanism()
# The library a benchmark or an outside build points the suite at (tests/bench/test_bench.py).
LIB = Path(os.environ.get("HMGEN_LIB", cbuild.paths().lib))


@dataclass(frozen=True)
class Verified:
    """A gate-verified build of one mechanism, in a temp folder.

    lib, generated, stamp, meta: paths; paths: ``codegen.cbuild.paths``
    for the same folders (hmsim, batch land next to lib); params: the
    parameter files the gate used; gate_output: its printed table."""

    name: str
    lib: Path
    generated: Path
    stamp: Path
    meta: Path
    paths: cbuild.Paths
    params: tuple
    gate_output: str


def parameter_files(name: str) -> list[Path]:
    """The params/*.toml that declare ``mechanism = name``."""
    return VP.files_for(PARAMS, name)


def _made(name: str) -> Verified | None:
    """`make`'s gated build of ``name``, if it is current (see the module doc)."""
    if os.environ.get("HMGEN_TEST_OWN_BUILD"):
        return None
    from hmgen.runtime.errors import UnverifiedLibraryError
    from hmgen.runtime.stamp import require_verified

    src = cbuild.paths(name)
    files = parameter_files(name)
    sources = [f for f in src.generated.iterdir() if f.is_file() and f.suffix in (".c", ".h", ".inc", ".json")]
    if not (files and src.meta.exists() and not is_stale(src.lib, sources)):
        return None
    try:
        require_verified(src.generated, src.stamp)
    except UnverifiedLibraryError:
        return None
    return Verified(name, src.lib, src.generated, src.stamp, src.meta, src, tuple(files), "(gated by make verify)")


def _verify(name: str, root: Path) -> Verified:
    made = _made(name)
    if made is not None:
        return made
    src = cbuild.paths(name)
    if not src.meta.exists():
        # A description registered but not generated yet (work in progress);
        # `make verify` and `make check-generated` stay strict about it.
        pytest.skip(f"{name} is registered but {src.meta} does not exist: run `make derive`")
    gen = root / "generated"
    gen.mkdir(parents=True)
    for f in src.generated.iterdir():
        if f.is_file():
            shutil.copy2(f, gen / f.name)
    paths = cbuild.paths(name, generated=gen, build=root / "build")
    cbuild.compile_shared(paths.sources, paths.lib, include=[gen])
    files = parameter_files(name)
    if not files:
        pytest.skip(f"no params/*.toml declares mechanism = {name!r}: the gate needs a parameter file")
    from hmgen.verify.gate import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        rc = main(["--mechanism", name, "--lib", str(paths.lib), "--generated", str(gen),
                   "--stamp", str(paths.stamp), "--params", *map(str, files)])
    if rc != 0:
        pytest.fail(f"the gate rejected {name} (exit {rc}):\n{buf.getvalue()}")
    return Verified(name, paths.lib, gen, paths.stamp, paths.meta, paths, tuple(files), buf.getvalue())


@pytest.fixture(scope="session")
def verified(tmp_path_factory):
    """``verified(name=None) -> Verified``: the mechanism's library, built
    and passed by the gate once per session (default: the five-bar)."""
    cache: dict[str, Verified] = {}

    def get(name: str | None = None) -> Verified:
        name = name or DEFAULT
        if name not in cache:
            cache[name] = _verify(name, tmp_path_factory.mktemp(f"verified-{name}"))
        return cache[name]

    return get


@dataclass(frozen=True)
class SimEnv:
    """What ``python -m hmgen.sim run`` needs, gate-verified: ``paths`` is a
    :class:`sim.run.Paths` (lib, hmsim, generated, stamp); ``verified`` the build."""

    paths: object
    verified: Verified


@pytest.fixture(scope="session")
def sim_env(verified, tmp_path_factory):
    """``sim_env(name=None) -> SimEnv``: a verified library plus its C loop
    (``libhmsim_<p>.so``), compiled next to it in the session temp folder."""
    cache: dict[str, SimEnv] = {}

    def get(name: str | None = None) -> SimEnv:
        name = name or DEFAULT
        if name not in cache:
            from hmgen.sim.cloop import build_library, library_is_stale
            from hmgen.sim.run import Paths

            v = verified(name)
            hmsim = v.paths.hmsim
            made = v.lib.parent == cbuild.paths(name).lib.parent
            if not made or library_is_stale(hmsim, v.generated):  # sim.cloop's own rule for its library
                out = tmp_path_factory.mktemp(f"hmsim-{name}") / hmsim.name if made else hmsim  # never into build/
                hmsim = build_library(out, v.generated, name=name)
                # the loop refuses sources without a stamp beside it: the gate's
                # stamp of these same sources (copied, never written here)
                if hmsim.parent != v.stamp.parent:
                    shutil.copy2(v.stamp, hmsim.parent / v.stamp.name)
            cache[name] = SimEnv(Paths(v.lib, hmsim, v.generated, v.stamp), v)
        return cache[name]

    return get


@pytest.fixture(scope="session")
def env(sim_env):
    """The default mechanism's :class:`SimEnv`."""
    return sim_env()


def pytest_report_header(config):
    return f"hmgen: libraries under test are built from generated/ and gated per session ({', '.join(MECHANISMS)})"


def binding(v: Verified):
    from hmgen.runtime.binding import Library

    return Library(v.lib, v.meta)


@pytest.fixture(scope="session")
def fb(verified):
    """The default mechanism's gate-verified library through runtime.binding."""
    return binding(verified())


@pytest.fixture(scope="session")
def meta(verified):
    return load_meta(verified().meta)


@pytest.fixture(scope="session")
def ref(meta):
    """The independent reference for the default mechanism."""
    return Reference(meta)


@pytest.fixture(scope="session")
def tables(meta):
    """label -> p for the default mechanism's parameter files (params/*.toml)."""
    return {f.stem: VP.load(f, meta) for f in parameter_files(DEFAULT)}


@pytest.fixture(scope="session")
def param_sets(ref, tables):
    """[(label, p)]: the parameter files, two random sets, one with a reachable boundary."""
    return _parameter_sets(ref, np.random.default_rng(12345), list(tables.items()), n_random=2, n_boundary=1)


def closure_bound(ref, p, measure):
    """Round-off bound of the loop-closure residual [m]: q_dep carries
    ~eps/measure relative error, the residual sums terms of size <= the
    length scale; 64 ulp of it over the measure is a generous bound."""
    return 64 * EPS * ref.machine(p).length_scale / measure


@pytest.fixture(scope="session")
def ref_states(ref, param_sets):
    """Consistent states (reference-solved), 10 per mode per parameter set."""
    rng = np.random.default_rng(777)
    out = []
    for label, p in param_sets:
        for s in sample_states(ref, rng, p, 10, label, min_measure=0.1):
            res = ref.closure_residual(s.p, s.q, ref.dependent(s.p, s.mode, s.q))
            assert res <= closure_bound(ref, s.p, s.measure), f"reference closure residual {res:.3e} m at {label} {s.q}"
            out.append(s)
    return out


@pytest.fixture(scope="session")
def states(fb, ref, param_sets):
    """Consistent states checked with the library's own dependent coordinates."""
    rng = np.random.default_rng(4242)
    out = []
    for label, p in param_sets:
        for s in sample_states(ref, rng, p, 10, label, min_measure=0.1):
            res = ref.closure_residual(s.p, s.q, fb.dependent_angles(s.p, s.mode, s.q))
            assert res <= closure_bound(ref, s.p, s.measure), (
                f"library closure residual {res:.3e} m at {label} mode={s.mode} q={s.q}")
            out.append(s)
    return out


@dataclass(frozen=True)
class Machine:
    """One registered mechanism for a generic test: name, gate-verified
    build, binding, meta, reference and its first parameter file's p."""

    name: str
    verified: Verified
    lib: object
    meta: dict
    ref: Reference
    p: np.ndarray


@pytest.fixture(scope="session", params=MECHANISMS)
def machine(request, verified):
    """Each registered mechanism in turn (parametrised)."""
    v = verified(request.param)
    m = load_meta(v.meta)
    return Machine(request.param, v, binding(v), m, Reference(m), VP.load(v.params[0], m))


@pytest.fixture
def approx():
    return assert_approx


# The seven-bar costs about five times the other descriptions to derive and
# compile; the tests that run for every registered description run it in
# `make test-slow` (CI runs both), except the files written for it.
_SEVENBAR_FAST = {"test_sevenbar.py", "test_sim_load.py", "test_every_description_under_asan.py"}


# Layers whose every test compiles or loads C: marked needs_cc, and skipped
# with one reason where the machine has no C compiler.
_NEEDS_CC_LAYERS = ("c", "gate", "fmi")


@pytest.hookimpl(tryfirst=True)  # before pytest's own -m deselection reads the marks
def pytest_collection_modifyitems(config, items):
    slow = pytest.mark.slow
    no_cc = shutil.which(cbuild.cc()) is None
    here = Path(__file__).resolve().parent
    for item in items:
        path = Path(str(item.fspath)).resolve()
        if path.is_relative_to(here) and path.relative_to(here).parts[0] in _NEEDS_CC_LAYERS:
            item.add_marker(pytest.mark.needs_cc)
        if no_cc and item.get_closest_marker("needs_cc"):
            item.add_marker(pytest.mark.skip(reason=f"needs a C compiler ({cbuild.cc()} not found)"))
        callspec = getattr(item, "callspec", None)
        if callspec is None or Path(str(item.fspath)).name in _SEVENBAR_FAST:
            continue
        if any(isinstance(v, str) and v == "sevenbar" for v in callspec.params.values()) or "sevenbar" in callspec.id:
            item.add_marker(slow)
