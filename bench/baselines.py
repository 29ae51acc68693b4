"""The alternatives a user would pick, timed on the same states.

Every ``time_*`` function returns ``{"inverse_dynamics": stats, ...}`` (ns
per call, see :func:`bench.harness.stats`) and checks first, on a few
states, that the alternative computes what our library computes, so that a
fast wrong answer cannot win a row.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from .harness import BUILD, CSRC, States, stats, time_python

# Largest relative difference we accept before timing an alternative
# (relative to max(|ours|, 1)); lambdify and CasADi evaluate the same
# expressions in another order, the reference is an independent derivation.
AGREE_TOL = 1e-8


def _check(name, ours, theirs, tol=AGREE_TOL):
    ours, theirs = np.asarray(ours, float).ravel(), np.asarray(theirs, float).ravel()
    err = float(np.max(np.abs(ours - theirs)) / max(float(np.max(np.abs(ours))), 1.0))
    if not err <= tol:
        raise AssertionError(f"{name} disagrees with the C library: rel. error {err:.3g}\n ours  {ours}\n"
                             f" theirs {theirs}")
    return err


def lib_reference(lib, st: States, i):
    p = st.p
    return (lib.inverse_dynamics(p, 1, st.q(i), st.dq(i), st.ddq(i)),
            lib.forward_dynamics(p, 1, st.q(i), st.dq(i), st.tau(i)))


# --------------------------------------------------------------------------- ctypes per call
def time_binding(lib, st: States, repeats, calls) -> dict:
    """runtime.binding per call: argument checks, numpy allocation, ctypes."""
    p = st.p
    return {
        "inverse_dynamics": time_python(lambda i: lib.inverse_dynamics(p, 1, st.q(i), st.dq(i), st.ddq(i)),
                                        st, repeats, calls),
        "forward_dynamics": time_python(lambda i: lib.forward_dynamics(p, 1, st.q(i), st.dq(i), st.tau(i)),
                                        st, repeats, calls),
    }


# --------------------------------------------------------------------------- SymPy lambdify
def build_lambdify(model, modules: str, variant: str):
    """Inverse-dynamics callables f(p, mode, q, dq, ddq) from SymPy.

    variant "model.lambdify": DerivedModel.lambdify, the documented path - the
      closed-form dependent angles are substituted into the expression before
      lambdify (with cse=True).
    variant "two-stage": what a careful user writes instead - one lambdified
      function for (q3, q4) and one for tau with q3, q4 as arguments.
    Returns (f_inverse, build seconds).
    """
    import sympy as sp

    t0 = time.perf_counter()
    tau = model.dynamics.inverse_dynamics
    if variant == "model.lambdify":
        f = model.lambdify(tau, modules=modules)
    elif variant == "two-stage":
        args = (*model.params, *model.q_all, *model.dq, *model.ddq)
        ft = sp.lambdify(args, model.physical(tau).tolist(), modules=modules, cse=True)
        fq = sp.lambdify((*model.params, model.mode, *model.q_ind), list(model.kinematics.q_dep_solution),
                         modules=modules, cse=True)

        def f(p, mode, q, dq=(0.0, 0.0), ddq=(0.0, 0.0)):
            return ft(*p, *q, *fq(*p, mode, *q), *dq, *ddq)
    else:
        raise ValueError(variant)
    return f, time.perf_counter() - t0


def time_lambdify(model, lib, st: States, modules: str, variant: str, repeats, calls) -> dict:
    f, build = build_lambdify(model, modules, variant)
    p = list(map(float, st.p))
    rows = [(tuple(st.q(i)), tuple(st.dq(i)), tuple(st.ddq(i))) for i in range(st.n)]
    err = max(_check(f"lambdify[{modules}, {variant}]", lib_reference(lib, st, i)[0], f(p, 1, *rows[i]))
              for i in range(3))
    return {"inverse_dynamics": time_python(lambda i: f(p, 1, *rows[i]), st, repeats, calls),
            "build_seconds": build, "max_rel_error": err}


# --------------------------------------------------------------------------- CasADi from Python
def time_casadi(model, lib, st: States, repeats, calls) -> dict:
    """The CasADi SX Functions the C is generated from, called from Python
    (positional call, numpy in, DM out)."""
    from hmgen.codegen.declarations import build

    ex = {e.name: e.casadi for e in build(model, "fivebar")}
    fi, ff = ex["fivebar_inverse_dynamics"], ex["fivebar_forward_dynamics"]
    p = st.p
    err = 0.0
    for i in range(3):
        ti, tf = lib_reference(lib, st, i)
        err = max(err, _check("casadi inverse", ti, np.asarray(fi(p, 1.0, st.q(i), st.dq(i), st.ddq(i))[0])),
                  _check("casadi forward", tf, np.asarray(ff(p, 1.0, st.q(i), st.dq(i), st.tau(i))[0])))
    return {
        "inverse_dynamics": time_python(lambda i: fi(p, 1.0, st.q(i), st.dq(i), st.ddq(i)), st, repeats, calls),
        "forward_dynamics": time_python(lambda i: ff(p, 1.0, st.q(i), st.dq(i), st.tau(i)), st, repeats, calls),
        "max_rel_error": err,
    }


# --------------------------------------------------------------------------- numpy FD reference
def time_reference(lib, st: States, repeats, calls) -> dict:
    """verify/reference.py: Newton loop closure + complex-step Christoffel
    symbols, pure Python/numpy (the verification gate's reference), for the
    default mechanism."""
    import json

    from hmgen.codegen import cbuild
    from hmgen.verify.reference import Reference

    numeric = Reference(json.loads(cbuild.paths().meta.read_text(encoding="utf-8")))
    p = st.p
    err = 0.0
    for i in range(3):
        ti, tf = lib_reference(lib, st, i)
        err = max(err, _check("reference inverse", ti, numeric.inverse_dynamics(p, 1, st.q(i), st.dq(i), st.ddq(i)),
                              1e-9),
                  _check("reference forward", tf, numeric.forward_dynamics(p, 1, st.q(i), st.dq(i), st.tau(i)),
                         1e-9))
    return {
        "inverse_dynamics": time_python(lambda i: numeric.inverse_dynamics(p, 1, st.q(i), st.dq(i), st.ddq(i)),
                                        st, repeats, calls),
        "forward_dynamics": time_python(lambda i: numeric.forward_dynamics(p, 1, st.q(i), st.dq(i), st.tau(i)),
                                        st, repeats, calls),
        "max_rel_error": err,
    }


# --------------------------------------------------------------------------- MuJoCo
def time_mujoco(lib, st: States, repeats, calls) -> dict:
    """mj_inverse and mj_forward on the MJCF five-bar (bench/mujoco_fivebar.py).

    State setting (qpos/qvel/qacc from our coordinates) is done once per
    state outside the timed loop: the loop copies a precomputed state vector
    into mjData with numpy and calls the function, so the row measures
    MuJoCo plus one small numpy copy and the Python call (~1 us; the
    "mj_* (C loop)" rows below remove the Python part).
    """
    import mujoco

    from .mujoco_fivebar import MjFiveBar, agreement

    mj = MjFiveBar(st.p)
    rows = [(st.q(i), st.q34[i], st.dq(i), st.ddq(i), st.tau(i)) for i in range(st.n)]
    agree = agreement(mj, lib, st.p, rows[:8])
    m, d = mj.model, mj.data
    qpos, qvel, qacc = [], [], []
    for q, q34, dq, ddq, _ in rows:
        mj.set_state(q, q34, dq, ddq)
        qpos.append(d.qpos.copy())
        qvel.append(d.qvel.copy())
        qacc.append(d.qacc.copy())
    qpos, qvel, qacc = np.array(qpos), np.array(qvel), np.array(qacc)
    ctrl = st.rows[:, 6:8].copy()

    def inv(i):
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        d.qacc[:] = qacc[i]
        mujoco.mj_inverse(m, d)

    def fwd(i):
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        d.ctrl[:] = ctrl[i]
        mujoco.mj_forward(m, d)

    def fwd_only(i):  # Python overhead of the loop body without the MuJoCo call
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        d.ctrl[:] = ctrl[i]

    return {"inverse_dynamics": time_python(inv, st, repeats, calls),
            "forward_dynamics": time_python(fwd, st, repeats, calls),
            "python_overhead": time_python(fwd_only, st, repeats, calls),
            "agreement": agree, "nefc": int(d.nefc), "version": mujoco.__version__}


def _stale(out: Path, inputs) -> bool:
    return not out.exists() or any(Path(f).stat().st_mtime > out.stat().st_mtime for f in inputs)


def _ours_build_args():
    """Compiler arguments that give a peer harness our plant header and library."""
    from hmgen.codegen import cbuild

    paths = cbuild.paths()
    return ([f"-I{paths.generated}", f"-I{CSRC}", f'-DHM_PLANT_HEADER="{paths.name}_plant.h"'],
            [f"-L{paths.lib.parent}", f"-l{paths.name}", f"-Wl,-rpath,{paths.lib.parent}"],
            [paths.header, paths.plant_header, CSRC / "peer_ours.h"])


def build_mujoco_harness(out=None) -> Path:
    """Compile bench/csrc/bench_mujoco.c against the importable wheel's
    libmujoco.so and our library (one binary per MuJoCo version)."""
    import mujoco

    from hmgen.codegen import cbuild

    pkg = Path(mujoco.__file__).resolve().parent
    so = sorted(pkg.glob("libmujoco.so*"))
    if not so:
        raise FileNotFoundError(f"no libmujoco.so in {pkg}")
    out = Path(out or BUILD / f"bench_mujoco_{mujoco.__version__}")
    src = CSRC / "bench_mujoco.c"
    inc, link, deps = _ours_build_args()
    if not _stale(out, [src, *deps]):
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    # MuJoCo's headers need C11 and are not -pedantic clean: the strict set
    # with its standard swapped and -pedantic dropped.
    flags = ["-std=c11" if f.startswith("-std=") else f for f in cbuild.FLAGS["strict"] if f != "-pedantic"]
    tmp = out.with_name(out.name + ".tmp")
    cmd = [cbuild.cc(), *flags, *inc, f"-I{pkg / 'include'}", "-o", str(tmp), str(src),
           f"-L{pkg}", f"-l:{so[0].name}", f"-Wl,-rpath,{pkg}", *link, *cbuild.FLAGS["libs"]]
    subprocess.run(cmd, check=True)
    tmp.replace(out)
    return out


# The MuJoCo model variants the per-call rows time (bench/mujoco_fivebar.py):
# "defaults" leaves timestep, integrator, solver and constraint softness to
# MuJoCo, as a user's MJCF does; "stiff" is the model the agreement check
# and the closed loop use.
MJ_VARIANTS = {"defaults": dict(timestep=None, integrator=None), "stiff": dict(timestep=1e-4, integrator="RK4")}


def time_mujoco_c(lib, st: States, repeats, calls, settings: str = "stiff", mode: str = "cycle") -> dict:
    """mj_inverse and mj_forward timed in C next to our library's calls,
    in one process (bench/csrc/bench_mujoco.c), after checking the model
    agrees with our library on a few states.

    Returns per-call stats for "inverse_dynamics"/"forward_dynamics"
    (MuJoCo) and "ours" {"inverse"/"forward"/"model_inverse"/"model_forward"},
    the same-process ratios and the mean solver iterations per mj_forward.
    """
    import mujoco

    from .mujoco_fivebar import MjFiveBar, agreement, mjcf

    exe = build_mujoco_harness()
    kw = MJ_VARIANTS[settings]
    mj = MjFiveBar(st.p, settings=settings, **kw)
    agree = agreement(mj, lib, st.p, [(st.q(i), st.q34[i], st.dq(i), st.ddq(i), st.tau(i)) for i in range(8)])
    m, d = mj.model, mj.data
    rows = []
    for i in range(st.n):
        mj.set_state(st.q(i), st.q34[i], st.dq(i), st.ddq(i))
        rows.append(np.concatenate([d.qpos, d.qvel, d.qacc, st.tau(i), st.q(i), st.dq(i), st.ddq(i), st.tau(i)]))
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "fivebar.xml"
        xml.write_text(mjcf(st.p, settings=settings, **kw))
        sf = Path(tmp) / "states.bin"
        np.concatenate([[st.n, m.nq, m.nv, m.nu, len(st.p)], st.p, np.ravel(rows)]).astype("<f8").tofile(sf)
        out = subprocess.run([str(exe), str(xml), str(sf), str(repeats), str(calls), mode], check=True,
                             capture_output=True, text=True).stdout
    raw = json.loads(out)
    ours = {k: stats(raw[f"ours_{k}"]) for k in ("inverse", "forward", "model_inverse", "model_forward")}
    res = {"inverse_dynamics": stats(raw["mj_inverse"]), "forward_dynamics": stats(raw["mj_forward"]),
           "ours": ours, "settings": settings, "mode": mode, "version": mujoco.__version__,
           "forward_solver_iterations": raw["forward_solver_iterations"], "nefc": raw["nefc"],
           "agreement": agree}
    res["same_process_ratios"] = same_process_ratios(raw["mj_inverse"], raw["mj_forward"], raw)
    return res


def same_process_ratios(their_inv, their_fwd, raw) -> dict:
    """Median over repeats of (their time / our time) within each repeat,
    for our flat and validated-model calls."""
    out = {}
    for form in ("", "model_"):
        for fn, theirs in (("inverse", their_inv), ("forward", their_fwd)):
            ours = np.asarray(raw[f"ours_{form}{fn}"], float)
            out[f"{form}{fn}"] = float(np.median(np.asarray(theirs, float) / ours))
    return out


def mujoco_instructions(st: States, calls: int = 500) -> dict | None:
    """Instructions per call (callgrind, inclusive) of mj_inverse, mj_forward
    and our calls, for each model variant and harness mode: deterministic,
    so it separates the model, the harness and the version from the load on
    a shared machine.  None without valgrind."""
    import re
    import shutil

    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        return None
    import mujoco

    from hmgen.codegen import cbuild

    from .mujoco_fivebar import MjFiveBar, mjcf

    prefix = cbuild.default_mechanism()
    fns = {"mj_inverse": "mj_inverse", "mj_forward": "mj_forward", "ours_inverse": f"{prefix}_inverse_dynamics",
           "ours_forward": f"{prefix}_forward_dynamics", "ours_model_inverse": f"{prefix}_model_inverse_dynamics",
           "ours_model_forward": f"{prefix}_model_forward_dynamics"}
    exe = build_mujoco_harness()
    out: dict = {"version": mujoco.__version__, "calls": calls}
    for settings, kw in MJ_VARIANTS.items():
        mj = MjFiveBar(st.p, settings=settings, **kw)
        m, d = mj.model, mj.data
        rows = []
        for i in range(st.n):
            mj.set_state(st.q(i), st.q34[i], st.dq(i), st.ddq(i))
            rows.append(np.concatenate([d.qpos, d.qvel, d.qacc, st.tau(i), st.q(i), st.dq(i), st.ddq(i),
                                        st.tau(i)]))
        for mode in ("cycle", "fixed"):
            with tempfile.TemporaryDirectory() as tmp:
                xml = Path(tmp) / "fivebar.xml"
                xml.write_text(mjcf(st.p, settings=settings, **kw))
                sf = Path(tmp) / "states.bin"
                np.concatenate([[st.n, m.nq, m.nv, m.nu, len(st.p)], st.p, np.ravel(rows)]).astype("<f8").tofile(sf)
                cg = Path(tmp) / "cg.out"
                subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}",
                                *(f"--toggle-collect={f}" for f in fns.values()), str(exe), str(xml), str(sf), "1",
                                str(calls), mode], check=True, capture_output=True)
                text = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(cg)], check=True,
                                      capture_output=True, text=True).stdout
            found = {}
            for mt in re.finditer(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+\S*?:(\w+) \[", text, re.M):
                found.setdefault(mt.group(2), int(mt.group(1).replace(",", "")))
            # warm-up round + one timed round, each `calls` calls per function
            out[f"{settings}/{mode}"] = {k: found.get(f, 0) / (2 * calls) for k, f in fns.items()}
    return out
