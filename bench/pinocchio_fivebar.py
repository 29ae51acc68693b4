"""Pinocchio as a peer: the mechanism of ``generated/<p>_meta.json`` as a
Pinocchio tree plus one loop constraint, timed in C++ against the wheel's
libpinocchio next to our library (bench/csrc/bench_pinocchio.cpp).

The tree, the loop and every number come from the meta.json description
and the parameter vector: each body is a revolute joint about z on its
proximal point (a ground point or a point of an earlier body), with its
mass centre, mass and inertia; the loop's two points become a
``CONTACT_3D`` constraint.  Our coordinates are absolute angles, Pinocchio's
are relative to the parent, so :meth:`Tree.relative` maps one to the other;
the harness forms the full velocity from the loop's null space itself.

Two properties of Pinocchio this depends on, both checked by the benchmark
(:func:`caveats`):

* the bodies must be added in depth-first order (each chain from the
  ground to its tip before the next chain); in the order of the
  description (link1, link2, link3, link4) ``constraintDynamics`` returns
  wrong accelerations without any error;
* ``ProximalSettings.mu`` must be positive: the z row of a 3D point
  constraint on a planar chain is identically zero, so the constraint
  Jacobian is rank-deficient and the default mu = 0 factorises a singular
  matrix (NaN).
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .harness import BUILD, CSRC, States, stats

# Proximal settings of the timed rows: the cheapest we found that agree with
# our library to round-off on Table 1 (mu = 1e-8: one iteration leaves
# ~2e-8 from the regularisation, the second removes it, to ~1e-14; mu =
# 1e-12 with one iteration leaves ~2e-12).  The benchmark checks the
# agreement before timing.
MU = 1e-8
MAX_ITER = 2
AGREE_TOL = 1e-9


class Tree:
    """The mechanism as a Pinocchio tree.

    order : body names in insertion order; parent[i] : index in ``order`` of
    body i's parent (-1 = ground); joint[i] : (x, y) of its joint in the
    parent's frame (the world for a ground parent); com, mass, inertia per
    body; loop : ((body, x, y), (body, x, y)) in the bodies' frames;
    coordinate : our coordinate name per body; gravity : (gx, gy).
    """

    def __init__(self, meta: dict, p, order: str = "depth-first"):
        mech = meta["mechanism"]
        names = [q["name"] for q in meta["parameters"]]
        value = dict(zip(names, (float(x) for x in p)))

        def num(expr) -> float:
            s = str(expr).strip()
            if s in value:
                return value[s]
            try:
                return float(s)
            except ValueError:
                raise ValueError(f"meta.json expression {s!r} is neither a number nor a parameter name") from None

        bodies = {b["name"]: b for b in mech["bodies"]}
        for b in mech["bodies"]:
            if b["type"] != "link":
                raise ValueError(f"body {b['name']!r} is a {b['type']}: the Pinocchio peer handles revolute links only")
        ground = {g["name"]: (num(g["x"]), num(g["y"])) for g in mech["ground"]}
        owner = {pt["name"]: (b["name"], num(pt["along"]), num(pt["across"])) for b in mech["bodies"]
                 for pt in b["points"]}
        parent_of = {}
        for b in mech["bodies"]:
            prox = b["proximal"]
            if prox in ground:
                parent_of[b["name"]] = (None, *ground[prox])
            elif prox in owner:
                parent_of[b["name"]] = owner[prox]
            else:
                raise ValueError(f"body {b['name']!r}: proximal point {prox!r} is neither ground nor a body's point")
        described = [b["name"] for b in mech["bodies"]]
        if order == "depth-first":
            seq: list[str] = []

            def visit(name):
                seq.append(name)
                for child in described:
                    if parent_of[child][0] == name:
                        visit(child)

            for name in described:
                if parent_of[name][0] is None:
                    visit(name)
        elif order == "described":
            seq = described
        else:
            raise ValueError(f"order must be 'depth-first' or 'described', got {order!r}")
        self.order = seq
        idx = {n: i for i, n in enumerate(seq)}
        self.parent = [-1 if parent_of[n][0] is None else idx[parent_of[n][0]] for n in seq]
        self.joint = [parent_of[n][1:] for n in seq]
        self.com = [(num(bodies[n]["com"]["along"]), num(bodies[n]["com"]["across"])) for n in seq]
        self.mass = [num(bodies[n]["mass"]) for n in seq]
        self.inertia = [num(bodies[n]["inertia"]) for n in seq]
        self.coordinate = [bodies[n]["coordinate"] for n in seq]
        if len(mech["loops"]) != 1:
            raise ValueError("the Pinocchio peer handles one loop")
        loop = mech["loops"][0]
        self.loop = tuple((idx[owner[pt][0]], owner[pt][1], owner[pt][2]) for pt in (loop["a"], loop["b"]))
        d = mech["gravity"]["direction"]
        gv = value[mech["gravity"]["parameter"]]
        self.gravity = (gv * float(d[0]), gv * float(d[1]))
        coords = [c["name"] for c in meta["coordinates"]]
        self.col = [coords.index(c) for c in self.coordinate]  # our coordinate index of each body

    def model_file(self, path: Path) -> Path:
        rows = [len(self.order), *self.gravity]
        for i in range(len(self.order)):
            rows += [self.parent[i], *self.joint[i], *self.com[i], self.mass[i], self.inertia[i]]
        for body, x, y in self.loop:
            rows += [body, x, y]
        np.asarray(rows, float).astype("<f8").tofile(path)
        return path

    def relative(self, absolute) -> np.ndarray:
        """Joint values relative to the parent from our absolute ones, given
        in the order of meta.json's coordinates (any of angle, rate or
        acceleration: the map is linear)."""
        a = np.asarray(absolute, float)[self.col]
        return np.array([a[i] - (a[self.parent[i]] if self.parent[i] >= 0 else 0.0) for i in range(len(a))])


def _dist_path(dist: str, rel: str) -> Path:
    """A file of an installed wheel (no import: the Python bindings are not
    needed, only the C++ files the wheel ships)."""
    from importlib import metadata

    try:
        path = Path(metadata.distribution(dist).locate_file(rel))
    except metadata.PackageNotFoundError:
        raise FileNotFoundError(f"the {dist} wheel is not installed") from None
    if not path.exists():
        raise FileNotFoundError(f"{path} missing from the {dist} wheel")
    return path


def version() -> str:
    from importlib import metadata

    return metadata.version("pin")


def _prefix() -> Path:
    """The cmeel prefix of the libpinocchio wheel (pin's C++ half): headers
    and libpinocchio_default.so."""
    prefix = _dist_path("libpinocchio", "cmeel.prefix")
    if not (prefix / "include" / "pinocchio").is_dir():
        raise FileNotFoundError(f"no include/pinocchio under {prefix}")
    return prefix


def _eigen_include(prefix: Path) -> Path:
    """Eigen's headers: pin's wheels do not ship them (a build-time
    dependency), the cmeel-eigen wheel does."""
    cand = _dist_path("cmeel-eigen", "cmeel.prefix/include/eigen3")
    if not (cand / "Eigen" / "Core").exists():
        raise FileNotFoundError(f"no Eigen/Core under {cand}")
    return cand


# Compile definitions the wheel's CMake target pinocchio::pinocchio_default
# exports (lib/cmake/pinocchio/pinocchioTargets.cmake); the harness is built
# with them so it sees the same templates the library instantiated.
PIN_DEFINES = ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "BOOST_MPL_LIMIT_LIST_SIZE=30",
               "BOOST_MPL_LIMIT_VECTOR_SIZE=30", "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
               "BOOST_FUSION_INVOKE_MAX_ARITY=12")


def build_harness(out: Path | None = None) -> Path:
    """Compile bench/csrc/bench_pinocchio.cpp against the wheel (minutes on
    this machine: Pinocchio's templates; rebuilt only when a source changes)."""
    import shutil

    from .baselines import _ours_build_args, _stale

    prefix = _prefix()
    out = Path(out or BUILD / f"bench_pinocchio_{version()}")
    src = CSRC / "bench_pinocchio.cpp"
    inc, link, deps = _ours_build_args()
    if not _stale(out, [src, *deps]):
        return out
    cxx = shutil.which("c++") or shutil.which("g++")
    if not cxx:
        raise FileNotFoundError("no C++ compiler (c++ or g++) on PATH")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    # -isystem: warnings inside Pinocchio's headers are not ours to fix;
    # -Wno-deprecated-declarations: RigidConstraintModel, the constraint
    # type constraintDynamics takes, is marked "the API will change" in 4.x.
    cmd = [cxx, "-std=c++17", "-O2", "-DNDEBUG", "-Wall", "-Wextra", "-Werror", "-Wno-deprecated-declarations",
           *(f"-D{d}" for d in PIN_DEFINES), "-isystem", str(prefix / "include"), "-isystem",
           str(_eigen_include(prefix)), *inc, "-o", str(tmp), str(src), f"-L{prefix / 'lib'}", "-lpinocchio_default",
           f"-Wl,-rpath,{prefix / 'lib'}", *link]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    tmp.replace(out)
    return out


def _files(tmp: Path, meta, lib, st: States, order: str):
    tree = Tree(meta, st.p, order)
    mf = tree.model_file(tmp / f"model_{order}.bin")
    rows = [np.concatenate([st.q(i), st.dq(i), st.ddq(i), st.tau(i), tree.relative(np.concatenate([st.q(i), st.q34[i]]))])
            for i in range(st.n)]
    sf = tmp / f"states_{order}.bin"
    np.concatenate([[st.n, len(st.p)], st.p, np.ravel(rows)]).astype("<f8").tofile(sf)
    return tree, mf, sf


def _run(exe, mf, sf, repeats, calls, mu, max_iter) -> dict:
    out = subprocess.run([str(exe), str(mf), str(sf), str(repeats), str(calls), repr(float(mu)), str(int(max_iter))],
                         check=True, capture_output=True, text=True).stdout
    # printf writes a NaN as nan (or -nan), JSON wants NaN
    return json.loads(re.sub(r"(?<=[:\s])-?nan\b", "NaN", out))


def caveats(exe, meta, lib, st: States) -> dict:
    """The two settings that make Pinocchio right here, shown by running
    without each: mu = 0 (its default) and the described (not depth-first)
    body order.  Agreement only, no timing."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _, mf, sf = _files(tmp, meta, lib, st, "depth-first")
        mu0 = _run(exe, mf, sf, 1, 0, 0.0, 1)
        tree_d, mfd, sfd = _files(tmp, meta, lib, st, "described")
        described = _run(exe, mfd, sfd, 1, 0, MU, MAX_ITER)
    keep = ("inverse_max_rel", "forward_max_rel", "inverse_nan", "forward_nan")
    return {"mu_zero": {k: mu0[k] for k in keep}, "described_order": {k: described[k] for k in keep},
            "described_order_bodies": tree_d.order}


def time_pinocchio_c(lib, st: States, repeats, calls) -> dict:
    """constraintDynamics and the null-space inverse-dynamics route in C++,
    next to our library in the same process; refuses to time a Pinocchio
    that disagrees with the library."""
    from hmgen.codegen import cbuild

    meta = json.loads(cbuild.paths().meta.read_text(encoding="utf-8"))
    exe = build_harness()
    with tempfile.TemporaryDirectory() as tmp:
        tree, mf, sf = _files(Path(tmp), meta, lib, st, "depth-first")
        raw = _run(exe, mf, sf, repeats, calls, MU, MAX_ITER)
    for k in ("inverse_max_rel", "forward_max_rel"):
        if not raw[k] <= AGREE_TOL or raw[k.replace("max_rel", "nan")]:
            raise AssertionError(f"Pinocchio disagrees with the library: {k} = {raw[k]} over {raw['n_states']} "
                                 f"states (NaN: {raw[k.replace('max_rel', 'nan')]})")
    ours = {k: stats(raw[f"ours_{k}"]) for k in ("inverse", "forward", "model_inverse", "model_forward")}
    from .baselines import same_process_ratios

    return {"inverse_dynamics": stats(raw["pin_inverse"]), "forward_dynamics": stats(raw["pin_forward"]),
            "ours": ours, "version": version(), "body_order": tree.order,
            "mu": MU, "max_iter": MAX_ITER, "forward_mean_iterations": raw["forward_mean_iterations"],
            "agreement": {k: raw[k] for k in ("inverse_max_rel", "forward_max_rel", "n_states")},
            "same_process_ratios": same_process_ratios(raw["pin_inverse"], raw["pin_forward"], raw),
            "caveats": caveats(exe, meta, lib, st)}


def available() -> str | None:
    """None if the pin wheel (and Eigen's headers) are importable/present, else why not."""
    try:
        prefix = _prefix()
        _eigen_include(prefix)
    except FileNotFoundError as e:
        return f"Pinocchio C++ harness unavailable ({e}); install the [pinocchio] extra"
    return None


