"""CasADi interop of the generated library: ``casadi.external`` on the
compiled ``<p>_casadi.c`` gives the C API's numbers (through ctypes) and
the numbers of codegen/casadi_model.py's Functions, and the ``.casadi``
files in generated/ load back (``casadi.Function.load``) to the same
Functions, byte-stable across regenerations."""

from __future__ import annotations


import casadi as ca
import numpy as np
import pytest

from hmgen.codegen import cbuild
from tests import fresh
from hmgen.verify.gate import ik_geometry, servo_inputs
from hmgen.verify.library import Library, load_meta
from hmgen.verify.parameters import files_for, load
from hmgen.verify.reference import Reference
from hmgen.verify.sampling import sample_states

MECHANISMS = list(cbuild.mechanisms())
DEFAULT = cbuild.default_mechanism()
# The default mechanism in the fast suite; the others (the seven-bar's bodies
# take a minute to compile) behind the slow marker.
PARAMS = [pytest.param(n, marks=() if n == DEFAULT else pytest.mark.slow) for n in MECHANISMS]


def _casadi_dir(name):
    return cbuild.paths(name).generated / "casadi"


@pytest.fixture(scope="module", params=PARAMS)
def built(request, tmp_path_factory):
    name = request.param
    paths = cbuild.paths(name)
    meta = load_meta(paths.meta)
    tmp = tmp_path_factory.mktemp(name)
    ext = cbuild.compile_shared([_casadi_dir(name) / f"{name}_casadi.c"], tmp / f"lib{name}_casadi.so")
    clib = cbuild.compile_shared([s for s in paths.sources if not s.stem.endswith("_f32")], tmp / f"lib{name}.so")
    p = load(files_for(cbuild.REPO / "params", name)[0], meta)
    return name, meta, str(ext), Library(clib, meta), p


def _sigma(meta, mode):
    modes = meta["modes"]
    if modes["encoding"] == "sign":
        return [float(mode)]
    return [-1.0 if (mode >> j) & 1 else 1.0 for j in range(modes["count"])]


def _inputs(fn, s, rng, nq, ref):
    """{C argument name: value} for every input of meta function ``fn`` at
    sample ``s``: gains positive, the switching gain Ks zero (the CasADi
    body of sliding mode is its model part only), a short RK4 step, the
    inverse kinematics at the sample's own output point."""
    vals = {}
    names = {a["name"] for a in fn["args"]}
    if "target" in names:
        X, chains = ik_geometry(ref, s.p, s.mode, s.q)
        br = np.array([c["branch"] for c in chains])
        short = fn["name"].split("_", 1)[1]
        vals["target"] = X
        if short in ref.meta["inverse_kinematics"]["servo_functions"]:
            vals.update(servo_inputs(ref.meta, short, br, s.q))
        else:
            vals["branch"] = br
    for a in fn["args"]:
        nm, role, n = a["name"], a["role"], int(a["length"])
        if role == "out" or nm in vals:
            continue
        if role == "params":
            vals[nm] = s.p
        elif role == "mode":
            vals[nm] = s.mode
        elif role == "phi":
            vals[nm] = 2e-3 if nm == "h" else 0.05
        elif nm == "Ks":
            vals[nm] = np.zeros(n)
        elif role == "gain":
            vals[nm] = rng.uniform(1.0, 10.0, n)
        elif nm == "q":
            vals[nm] = s.q
        elif nm == "x":
            vals[nm] = np.concatenate([s.q, 0.1 * s.dq])
        elif nm == "q_des":
            vals[nm] = s.q + rng.normal(0, 0.05, nq)
        else:
            vals[nm] = rng.uniform(-1.0, 1.0, n)
    return vals


def _external_args(f, fn, vals, meta, mode):
    """The C inputs in the external body's order; the mode enters as sigma."""
    by = {**vals, "sigma": _sigma(meta, mode)}
    for a in fn["args"]:
        if a["role"] == "params":
            by["p"] = vals[a["name"]]
    return [np.atleast_1d(np.asarray(by[f.name_in(i)], float)) for i in range(f.n_in())]


def test_casadi_external_matches_the_c_api_and_the_casadi_functions(built):
    name, meta, ext, lib, p = built
    ref = Reference(meta)
    rng = np.random.default_rng(15)
    samples = sample_states(ref, rng, p, 3, "external", min_measure=0.2)
    fns = {e["function"]: e for e in meta["casadi"]["external_functions"]}
    worst = {}
    for suffix, fn in lib.functions.items():
        if fn["name"] not in fns:
            # a control step's RK4 tail is C: CasADi gets the law and rk4_step instead
            assert suffix.startswith("control_step_"), f"{fn['name']} has no casadi.external twin"
            continue
        e = fns[fn["name"]]
        f = ca.external(e["name"], ext)
        assert f.n_out() == len(e["outputs"]), e
        short = fn["name"].removeprefix(name + "_")
        path = _casadi_dir(name) / f"{name}_{short}.casadi"
        g = ca.Function.load(str(path)) if path.exists() else None
        nout = sum(1 for a in fn["args"] if a["role"] == "out")
        for s in samples:
            vals = _inputs(fn, s, rng, lib.nq, ref)
            c = lib.call(suffix, **vals)
            c = c if isinstance(c, tuple) else (c,)
            args = _external_args(f, fn, vals, meta, s.mode)
            x = f.call(args)
            for k in range(nout):
                want = np.asarray(c[k], float)
                got = np.asarray(x[k], float).reshape(want.shape, order="F") if want.ndim > 1 else \
                    np.asarray(x[k], float).ravel()
                scale = max(float(np.max(np.abs(want))), 1e-300)
                err = float(np.max(np.abs(got - want))) / scale
                worst[short] = max(worst.get(short, 0.0), err)
                # the same bodies, the same compiler: equal up to the optimiser's reassociation
                assert err <= 1e-13, f"{e['name']} output {k}: external {got} vs C {want}"
                if g is not None:
                    y = g.call(args)
                    yv = np.asarray(y[k], float).reshape(want.shape, order="F") if want.ndim > 1 else \
                        np.asarray(y[k], float).ravel()
                    assert float(np.max(np.abs(yv - want))) / scale <= 1e-12, \
                        f"{path.name} output {k}: {yv} vs C {want}"
            # the guard: the loop closes and the configuration is not singular where the C said OK
            gi = [i for i in range(f.n_out()) if f.name_out(i) == "guard"]
            if gi:
                guard = np.asarray(x[gi[0]], float).ravel()
                assert np.all(guard[:-1] >= 0) and abs(guard[-1]) >= meta["singularity_tol"], (e["name"], guard)
    print(name, "worst relative difference external vs C:", {k: f"{v:.1e}" for k, v in sorted(worst.items())})


def test_casadi_external_reads_long_long_indices(built):
    """The reason the TU exists: CasADi's loader calls <name>_work and the
    sparsity functions with casadi_int = long long; the sizes it reads must
    be the body's own."""
    name, meta, ext, lib, _ = built
    e = meta["casadi"]["external_functions"][0]
    f = ca.external(e["name"], ext)
    assert [f.name_in(i) for i in range(f.n_in())] == e["inputs"]
    assert [f.name_out(i) for i in range(f.n_out())] == e["outputs"]
    fn = next(x for x in meta["functions"] if x["name"] == e["function"])
    outs = [a for a in fn["args"] if a["role"] == "out"]
    assert [f.numel_out(i) for i in range(len(outs))] == [int(a["length"]) for a in outs]


def test_function_files_load_back_to_the_casadi_model_functions():
    """Function.load of each committed .casadi file equals the Function
    codegen/casadi_model.py builds now, at a consistent state."""
    from hmgen.codegen.casadi_model import casadi_model

    m = casadi_model(DEFAULT)
    meta = load_meta(cbuild.paths(DEFAULT).meta)
    p = load(files_for(cbuild.REPO / "params", DEFAULT)[0], meta)
    s = sample_states(Reference(meta), np.random.default_rng(3), p, 1, "load", min_measure=0.2)[0]
    files = sorted(_casadi_dir(DEFAULT).glob("*.casadi"))
    assert {f.stem.removeprefix(DEFAULT + "_") for f in files} == set(m.functions)
    rng = np.random.default_rng(4)
    for path in files:
        short = path.stem.removeprefix(DEFAULT + "_")
        f, g = m.function(short), ca.Function.load(str(path))
        assert [g.name_in(i) for i in range(g.n_in())] == [f.name_in(i) for i in range(f.n_in())]
        assert [g.name_out(i) for i in range(g.n_out())] == [f.name_out(i) for i in range(f.n_out())]
        args = []
        for i in range(f.n_in()):
            nm, n = f.name_in(i), f.numel_in(i)
            v = {"p": s.p, "sigma": m.sigma(s.mode), "q": s.q, "h": [1e-3],
                 "x": np.concatenate([s.q, 0.1 * s.dq])}.get(nm)
            args.append(np.asarray(v, float) if v is not None else rng.uniform(0.5, 1.0, n))
        a, b = f.call(args), g.call(args)
        for x, y in zip(a, b):
            x, y = np.asarray(x, float), np.asarray(y, float)
            assert np.all(np.isfinite(x)), (short, x)
            assert np.array_equal(x, y), f"{path.name}: loaded {y} vs built {x}"


@pytest.mark.slow
def test_function_files_are_byte_stable_across_hash_seeds(tmp_path):
    """Function.save depends only on the expression graph: two fresh
    generations under different hash seeds write the same .casadi bytes,
    and the committed ones are current (check-generated compares them)."""
    fresh.generate(tmp_path, [DEFAULT], seed="777", tree=cbuild.REPO)
    mine = {p.name: p.read_bytes() for p in (tmp_path / DEFAULT / "casadi").iterdir()}
    other = {p.name: p.read_bytes() for p in (fresh.folder(DEFAULT) / "casadi").iterdir()}
    committed = {p.name: p.read_bytes() for p in _casadi_dir(DEFAULT).iterdir() if p.is_file()}
    assert mine == other, sorted(k for k in mine if mine[k] != other.get(k))
    assert committed == other, f"generated casadi/ is stale: {sorted(k for k in other if other[k] != committed.get(k))}"
