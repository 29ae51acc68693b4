"""Write a plant or controller FMU for a registered mechanism.

The defaults come from the mechanism's own files: its parameter file and
start state from its scenario (the packaged scenario named after it, or the
one that reproduces a paper with it), the controller's gains and model from
that scenario's first sampled case of the law.  Anything given overrides
them.  Every value is checked here, with the library where the library is
the judge, before a byte is written.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tomllib
from pathlib import Path

import numpy as np

import hmgen
from hmgen.codegen import cbuild

from . import build as B
from . import render as R
from . import variables as V
from .errors import FmuError

KINDS = ("me", "cs", "both")
CORE_SOURCES = ("hmfmu.h", "hmfmu_common.c")


def default_scenario(mechanism: str) -> Path:
    """The packaged scenario named after ``mechanism``, else the one that
    reproduces a paper with it, else the first that uses it."""
    known = hmgen.scenarios()
    if mechanism in known:
        return known[mechanism]
    users = []
    for path in known.values():
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        if doc.get("mechanism") == mechanism:
            users.append((doc.get("report", {}).get("paper") is None, path.name, path))
    if not users:
        raise FmuError(f"no packaged scenario uses {mechanism}; give --scenario")
    return sorted(users)[0][2]


def _scenario(mechanism: str, scenario):
    path = hmgen.scenario_path(scenario) if scenario is not None else default_scenario(mechanism)
    try:
        sc = hmgen.load_scenario(path)
    except hmgen.HmgenError as e:
        raise FmuError(str(e)) from e
    if sc.mechanism != mechanism:
        raise FmuError(f"scenario {Path(path).name} is for {sc.mechanism}, not {mechanism}")
    return sc


def _params(path, mechanism: str):
    try:
        return hmgen.load_params(path, mechanism)
    except (hmgen.HmgenError, OSError) as e:
        raise FmuError(f"--params {path}: {e}") from e


def _case(sc, law: str, case_name: str | None):
    if case_name is not None:
        try:
            case = sc.case(case_name)
        except KeyError:
            known = ", ".join(c.name for c in sc.cases)
            raise FmuError(f"scenario has no case {case_name!r}; cases: {known}") from None
        if case.controller != law:
            raise FmuError(f"case {case_name} runs {case.controller}, not {law}")
        return case
    for c in sc.cases:
        if c.controller == law and c.control == "sampled":
            return c
    return None


def _check_state(lib, p, mode, q0, dq0) -> None:
    try:
        lib.dependent_angles(p, mode, q0)
        lib.energy(p, mode, q0, dq0)
    except hmgen.HmgenError as e:
        raise FmuError(f"the start state q = {list(q0)}, dq = {list(dq0)} is refused by the library: {e}") from e


def build_fmu(mechanism: str, out, *, params=None, fmi_version: int = 2, kind: str = "both",
              controller: str | None = None, scenario=None, case: str | None = None, mode: int | None = None,
              q0=None, dq0=None, step: float | None = None, gains: dict | None = None, cache_dir=None,
              sanitize: bool = False) -> Path:
    """Write the FMU ``out`` (a ``.fmu`` zip) and return its path.

    Parameters
    ----------
    mechanism : str
        A registered mechanism (``hmgen.mechanisms()``).
    params : path, optional
        Parameter file [SI]: the plant's, or the controller's model.
    fmi_version : {2, 3}
    kind : {"me", "cs", "both"}
        Model Exchange, Co-Simulation or both in one FMU (a controller is
        Co-Simulation only).
    controller : {"computed_torque", "sliding_mode", "adaptive"}, optional
        Write this law's controller FMU instead of the plant.
    scenario, case : optional
        Where defaults come from (see the module docstring).
    mode, q0, dq0, step : optional
        Assembly mode, start state [rad, rad/s; m, m/s] and the plant's
        internal RK4 step [s].
    gains : dict, optional
        Controller gains by the law's argument names (``{"Kp": [...]}``),
        over the case's; all of them where the scenario has no case of the law.
    cache_dir : path, optional
        Object cache shared between builds.
    sanitize : bool
        Build the binary under AddressSanitizer and UBSan (for tests: a
        process that loads it needs the sanitizer runtime preloaded).

    Raises
    ------
    FmuError
        Naming the option, parameter or state refused.
    """
    if mechanism not in hmgen.mechanisms():
        raise FmuError(f"unknown mechanism {mechanism!r}; known: {', '.join(hmgen.mechanisms())}")
    if fmi_version not in (2, 3):
        raise FmuError(f"FMI version {fmi_version!r}: 2 or 3")
    if kind not in KINDS:
        raise FmuError(f"kind {kind!r}: one of {', '.join(KINDS)}")
    if controller is not None and controller not in V.LAWS:
        raise FmuError(f"unknown controller {controller!r}; known: {', '.join(V.LAWS)}")
    if controller is not None and kind == "me":
        raise FmuError("a controller FMU is sampled: Co-Simulation only (--kind cs or both)")
    B.check_platform()
    include_fmi = B.fmi_headers()
    paths = cbuild.paths(mechanism)
    meta = json.loads(paths.meta.read_text(encoding="utf-8"))
    lib = hmgen.library(mechanism)
    sc = _scenario(mechanism, scenario)
    mode = sc.mode if mode is None else int(mode)
    if controller is None:
        layout, identifier, description = _plant(meta, lib, sc, mechanism, params, mode, q0, dq0, step)
        has_me, has_cs = kind in ("me", "both"), kind in ("cs", "both")
    else:
        layout, identifier, description = _controller(meta, lib, sc, mechanism, controller, case, params, mode, gains)
        has_me, has_cs = False, True
    return _write(Path(out), layout, meta, paths, sc, include_fmi, controller, fmi_version, identifier, description,
                  has_me, has_cs, cache_dir, sanitize)


def _plant(meta, lib, sc, mechanism, params, mode, q0, dq0, step):
    p = _params(params, mechanism) if params is not None else sc.p_plant
    x0 = sc.initial_state()
    q0 = x0[:lib.nq] if q0 is None else np.asarray(q0, dtype=float)
    dq0 = x0[lib.nq:] if dq0 is None else np.asarray(dq0, dtype=float)
    _check_state(lib, p, mode, q0, dq0)
    step = sc.dt / sc.substeps if step is None else float(step)
    description = (f"{mechanism}: the generated dynamics as a plant (states q, dq; inputs torques and the force "
                   f"on {meta['output']['point']})")
    return V.plant_layout(meta, p, q0, dq0, mode, step), f"{meta['prefix']}_plant", description


def _controller(meta, lib, sc, mechanism, controller, case, params, mode, gains):
    c = _case(sc, controller, case)
    adaptive = controller == "adaptive"
    if params is not None or c is None:
        p = _params(params, mechanism) if params is not None else sc.p_plant
        theta0 = lib.base_parameters(p) if adaptive else None
    else:
        # The adaptive law takes its geometry from the case's `geometry` file
        # and starts from the base parameters of its `model` (the scenario's rule).
        p = c.p_geometry if (adaptive and c.p_geometry is not None) else c.p_model
        theta0 = None
        if adaptive:
            theta0 = np.asarray(c.theta_hat0) if c.theta_hat0 is not None else lib.base_parameters(c.p_model)
    try:
        lib.base_parameters(p)
    except hmgen.HmgenError as e:
        raise FmuError(f"the controller's model parameters are refused: {e}") from e
    law_gains = {**(c.gains if c is not None else {}), **(gains or {})}
    layout = V.controller_layout(meta, controller, p, mode, law_gains, theta0)
    source = f"case {c.name} of {Path(sc.source).name}" if c is not None else "the caller"
    description = f"{mechanism}: the {controller} law, sampled at the communication step (gains from {source})"
    return layout, f"{meta['prefix']}_{controller}", description


def _write(out: Path, layout, meta, paths, sc, include_fmi, controller, fmi_version, identifier, description,
           has_me, has_cs, cache_dir, sanitize) -> Path:
    """Render, compile and zip."""
    cg = None
    if controller is None:
        cg = next(f["name"] for f in meta["casadi"]["external_functions"]
                  if f["function"] == f"{meta['prefix']}_dependent_angles")
    wrapper = [B.CSRC / n for n in CORE_SOURCES] + [B.CSRC / ("plant.c" if controller is None else "controller.c"),
                                                    B.CSRC / f"fmi{fmi_version}_api.c"]
    lib_unit, lib_files = B.library_units(paths, meta)
    cas_unit, cas_files = B.casadi_unit(paths, meta) if controller is None else (None, [])
    sources = {f.name: f for f in [*lib_files, *cas_files, *wrapper]}
    c_units = sorted(n for n in sources if n.endswith(".c"))
    inputs = hashlib.sha256(b"".join(sources[n].read_bytes() for n in sorted(sources))).hexdigest()
    ident = R.Identity(identifier=identifier, fmi_version=fmi_version, has_me=has_me, has_cs=has_cs,
                       description=description, generation_tool=f"hmgen {hmgen.__version__} (hmgen fmu)",
                       banner=f"Generated by hmgen fmu from {paths.meta.name}; do not edit.  Sources sha256: {inputs}",
                       meta_name=paths.meta.name, plant_header=paths.plant_header.name, cg_function=cg,
                       stop_time=sc.horizon, step_size=sc.dt)
    rendered = R.render_all(layout, ident, c_units)

    with B.staging() as tmp:
        src = tmp / "sources"
        src.mkdir()
        for name, f in sources.items():
            shutil.copyfile(f, src / name)
        (src / "hmfmu_config.h").write_text(rendered["sources/hmfmu_config.h"], encoding="utf-8")
        objs = tmp / "obj"
        objs.mkdir()
        cache = Path(cache_dir) if cache_dir is not None else None
        strict = [*cbuild.FLAGS["strict"], "-fPIC", "-fvisibility=hidden", *(cbuild.FLAGS["asan"] if sanitize else [])]
        # The FMU calls the flat and model forms only; the bounded-stack forms
        # would be most of the library's compile time (cbuild's "loop" flags).
        objects = [B.compile_object(src / lib_unit.name, strict + cbuild.FLAGS["loop"], [], objs, cache)]
        if cas_unit is not None:
            # Only the singularity measure, an output, comes from this unit, so
            # it is compiled without optimisation: the same IEEE arithmetic
            # under -std=c99 (no contraction), in a seventh of the compile time.
            objects.append(B.compile_object(src / cas_unit.name, [*strict, "-O0"], [], objs, cache))
        for w in wrapper:
            if w.suffix == ".c":
                objects.append(B.compile_object(src / w.name, strict, [include_fmi], objs, None))
        so = tmp / f"{identifier}.so"
        # -Bsymbolic: the library's exported names bind inside this binary,
        # even when a tool loads two FMUs of one mechanism into one process.
        sanitizer_link = cbuild.FLAGS["asan"][:1] if sanitize else []  # -fsanitize=...
        B.run_compiler([cbuild.cc(), "-shared", "-fPIC", "-Wl,-Bsymbolic", *sanitizer_link, "-o", str(so),
                        *map(str, objects), *cbuild.FLAGS["libs"]])
        files = {f"sources/{n}": (src / n).read_bytes() for n in sorted(f.name for f in src.iterdir())}
        for k, text in rendered.items():
            files[k] = text.encode("utf-8")
        files[f"binaries/{B.PLATFORM_DIR[fmi_version]}/{identifier}.so"] = so.read_bytes()
        return B.write_zip(out, files)
