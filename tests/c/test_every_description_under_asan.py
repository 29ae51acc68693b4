"""Every registered description, as generated (tests/fresh.py: under_test,
afresh on request) and compiled under ASan +
UBSan, answers every exported function correctly (issue 10's bug test).

For each mechanism of ``derive.mechanisms.REGISTRY`` this module takes its
generated folder, writes the C function table from its meta.json (tests/drivertable.py: nothing here or in the driver
lists the functions), compiles tests/csrc/asan_driver.c with the library's
sources under ``codegen.cbuild.FLAGS["strict"] + FLAGS["asan"]`` and feeds
it call records.  Per call the driver reports the status, whether the guard
canaries around the output survived, whether the inputs were left alone, and
the output bits (prefilled with NaN sentinels, so an unwritten value shows).

The checks:

* meta.json's argument lengths are the ones the dimensions imply (the
  dependent-coordinate output holds len(q_dep) values, not len(q_ind));
* at consistent states (sampled and solved by the independent reference in
  verify/, which reads only the geometry section of meta.json) every
  function returns OK, writes exactly its length of finite values and agrees
  with the reference;
* one broken rule at a time (NULL, mode, a parameter against its role, NaN
  or Inf input, negative gain or phi) gives that rule's status and leaves the
  output untouched; where the reference says the loop cannot close, every
  function says NOT_ASSEMBLED.

The generation is tests/fresh.py's (one per session, shared with the other
tests that need fresh C).  To show the test fails on an older code
generator, point it at that tree:
``HMGEN_CODEGEN_TREE=/tmp/old pytest tests/c/test_every_description_under_asan.py``
(``git archive 02b84b9 | tar -x -C /tmp/old``).  The reference then reads
the geometry from this tree's committed meta.json (the descriptions are the
same), because a meta from before the contract carries none.
"""

from __future__ import annotations

import json
import math
import os
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from hmgen.codegen import cbuild
from tests import drivertable, fresh

# The independent reference (product code since issue 10).
from hmgen.verify import parameters as vparams
from hmgen.verify import reference as vref
from hmgen.verify.reference import NotAssembled, Reference, Singular
from hmgen.verify.sampling import TOLERANCE_REL, sample_states, wrap

REPO = Path(__file__).resolve().parents[2]
DRIVER = REPO / "tests" / "csrc" / "asan_driver.c"
# Every registered description (those of HMGEN_CODEGEN_TREE when it is set).
MECHANISMS = {n: cbuild.mechanisms()[n] for n in fresh.available()}
SAN_ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
STATES = 24  # consistent states per mechanism (over its modes and parameter sets), every function at each


class Library:
    """One freshly generated, sanitizer-built library and its executor."""

    def __init__(self, name: str, folder: Path, exe: Path, meta: dict, ref_meta: dict):
        self.name, self.folder, self.exe, self.meta = name, folder, exe, meta
        self.fns = drivertable.functions(meta)
        self.index = {f["short"]: i for i, f in enumerate(self.fns)}
        self.status = {k: int(v) for k, v in meta["status"].items()}
        self.ref = Reference(ref_meta)

    def run(self, records):
        """[(function short name, mode, phi, null_arg, {input name: values})]
        -> [(status, inputs_unchanged, guards_intact, out array)]; fails the
        test on any sanitizer report."""
        lines = []
        for short, mode, phi, null_arg, values in records:
            f = self.fns[self.index[short]]
            toks = [str(self.index[short]), str(int(mode)), float(phi).hex(), str(null_arg)]
            for b, _, n in f["inputs"]:
                v = np.asarray(values[b], float).ravel()
                assert v.size == n, f"{f['name']}: input {b} needs {n} values, the test built {v.size}"
                toks += [float(x).hex() for x in v]
            lines.append(" ".join(toks))
        r = subprocess.run([str(self.exe), "--calls"], input="\n".join(lines) + "\n", capture_output=True,
                           text=True, env={**os.environ, **SAN_ENV}, timeout=120)
        report = r.stderr
        assert "AddressSanitizer" not in report and "runtime error" not in report and r.returncode == 0, (
            f"{self.name}: the sanitized library failed (exit {r.returncode}):\n{report[-6000:]}")
        out = []
        for line in r.stdout.splitlines():
            w = line.split()
            vals = np.array([struct.unpack(">d", bytes.fromhex(h))[0] for h in w[3:]])
            out.append((int(w[0]), w[1] == "1", w[2] == "1", vals, [int(h, 16) for h in w[3:]]))
        assert len(out) == len(records), f"{self.name}: {len(records)} calls sent, {len(out)} answered"
        return out


@pytest.fixture(scope="module")
def libs(tmp_path_factory) -> dict[str, Library]:
    """Every registered mechanism, as generated (tests/fresh.py: under_test) and built with the driver under the sanitizers, in parallel."""
    tmp = tmp_path_factory.mktemp("asan_every")
    cflags = [*cbuild.FLAGS["strict"], *cbuild.FLAGS["asan"]]
    compiles, out = [], {}
    for name in MECHANISMS:
        gen = fresh.under_test(name)
        meta = drivertable.load(gen / f"{name}_meta.json")
        ref_meta = meta if "mechanism" in meta else json.loads(cbuild.paths(name).meta.read_text(encoding="utf-8"))
        (tmp / name).mkdir()
        table = tmp / name / f"{name}_drivertable.h"
        table.write_text(drivertable.render(meta), encoding="utf-8")
        objs = []
        for src in [DRIVER, *fresh.double_sources(gen, meta)]:
            obj = tmp / name / (src.stem + ".o")
            objs.append(obj)
            compiles.append((f"{name}/{src.name}", [cbuild.cc(), *cflags, f"-I{gen}", f"-I{table.parent}",
                             f'-DDRV_TABLE_HEADER="{table.name}"', "-c", str(src), "-o", str(obj)], None, None))
        out[name] = (gen, meta, ref_meta, objs)
    try:
        fresh.run_parallel(compiles, "compile")
    except RuntimeError as exc:
        if "sanitize" in str(exc) and "cannot find" in str(exc):
            pytest.skip(f"sanitizer runtime not installed: {str(exc)[:300]}")
        raise
    fresh.run_parallel([(name, [cbuild.cc(), *cflags, *map(str, objs), *cbuild.FLAGS["libs"],
                                "-o", str(tmp / name / "asan_driver")], None, None)
                        for name, (_, _, _, objs) in out.items()], "link")
    return {name: Library(name, gen, tmp / name / "asan_driver", meta, ref_meta)
            for name, (gen, meta, ref_meta, _) in out.items()}


@pytest.fixture(params=list(MECHANISMS))
def lib(request, libs) -> Library:
    return libs[request.param]


def test_registry_lists_every_description():
    """A description module that is not registered would escape every
    check of this file."""
    modules = {p.stem for p in (REPO / "derive" / "mechanisms").glob("*.py") if p.stem != "__init__"}
    registered = {spec.partition(":")[0].rsplit(".", 1)[-1] for spec in cbuild.mechanisms().values()}
    assert modules == registered, f"descriptions {sorted(modules - registered)} are not in REGISTRY"


def _dims(meta):
    """Dimensions from the name lists (not from the "dimensions" record)."""
    return {"nq": len(meta["q_ind"]), "ndep": len(meta["q_dep"]), "np": len(meta["parameters"]),
            "ntheta": len(meta["theta"])}


# What each exported function returns, in terms of the dimensions.  A
# function not listed here is still called and checked for status, guards,
# finiteness and untouched outputs on failure; it just has no length oracle
# and no reference values (the tests print which).
def _expected_out_length(short, d):
    nq, nt = d["nq"], d["ntheta"]
    table = {"dependent_angles": d["ndep"], "mass_matrix": nq * nq, "coriolis_matrix": nq * nq,
             "mass_matrix_dot": nq * nq, "gravity_vector": nq, "inverse_dynamics": nq, "forward_dynamics": nq,
             "energy": 2, "base_parameters": nt, "regressor": nq * nt, "computed_torque": nq, "sliding_mode": nq,
             "output_kinematics": 2 + 2 + 2 + 2 * nq, "output_force": nq}
    return table.get(short)


CORE = ("dependent_angles", "mass_matrix", "coriolis_matrix", "mass_matrix_dot", "gravity_vector",
        "inverse_dynamics", "forward_dynamics", "energy", "base_parameters", "regressor", "computed_torque",
        "sliding_mode")


def test_library_exports_the_core_functions(lib):
    missing = [c for c in CORE if c not in lib.index]
    assert not missing, f"{lib.name} does not export {missing}"


def test_meta_lengths_follow_from_the_dimensions(lib):
    d = _dims(lib.meta)
    bad, unknown = [], []
    for f in lib.fns:
        want = _expected_out_length(f["short"], d)
        if want is None:
            unknown.append(f["name"])
        elif f["n_out"] != want:
            bad.append(f"{f['name']}: outputs {f['outs']} hold {f['n_out']} values, expected {want}")
        for b, role, n in f["inputs"]:
            # F is a planar force on the output point; every other input is p or per coordinate.
            want_in = d["np"] if role == "params" else 2 if b == "F" else d["nq"]
            if want is not None and n != want_in:
                bad.append(f"{f['name']}: input {b} has length {n}, expected {want_in}")
    if unknown:
        print(f"{lib.name}: no length oracle for {unknown}")
    assert not bad, "\n".join(bad)


# ---------------------------------------------------------------------- states
def _parameter_sets(lib):
    meta = lib.ref.meta
    files = vparams.files_for(REPO / "params", lib.name)
    sets = [(f.stem, vparams.load(f, meta)) for f in files]
    if not sets:
        sets = [(f"roles{i}", np.array(p)) for i, p in enumerate(drivertable.role_parameter_sets(meta))]
    return sets[:2]


def _inputs(sample, rng, nq, fns=(), ref=None, mode=None):
    """Values of every input name the API uses, at one consistent sample;
    an input this test does not know gets values by role and length.  With
    ``ref`` and ``mode``, the inverse kinematics' inputs at the sample's own
    output point."""
    q, dq = sample.q, sample.dq
    known = {}
    if ref is not None and ref.meta.get("inverse_kinematics", {}).get("available"):
        from hmgen.verify.gate import ik_geometry, servo_inputs

        X, chains = ik_geometry(ref, sample.p, mode, q)
        br = np.array([c["branch"] for c in chains])
        known = {"target": X, "branch": br}
        for fname in ref.meta["inverse_kinematics"]["servo_functions"]:
            known.update(servo_inputs(ref.meta, fname, br, q))
    known.update({"p": sample.p, "q": q, "dq": dq, "ddq": sample.ddq, "tau": sample.tau,
                  "x": np.concatenate([q, 0.01 * dq]),  # the RK4 state, slow so its stages stay near q
            "q_des": q + rng.uniform(-0.2, 0.2, nq), "dq_des": dq + rng.uniform(-1, 1, nq),
            "ddq_des": rng.uniform(-20, 20, nq), "Kp": rng.uniform(1, 400, nq), "Kv": rng.uniform(1, 40, nq),
            "P": rng.uniform(1, 40, nq), "Ks": rng.uniform(0.1, 5, nq), "F": rng.uniform(-5, 5, 2)})
    for f in fns:
        for b, role, n in f["inputs"]:
            if b not in known:
                known[b] = rng.uniform(0.5, 5, n) if role == "gain" else rng.uniform(-1, 1, n)
    return known


def _output_point(lib, p, mode, q, dq, ddq):
    """(x, v, a, J) of the meta's output point, from the reference's
    kinematics: J through the velocity map, a = J ddq + (dJ/dt) dq with
    dJ/dt dq by the complex step along dq."""
    point = lib.ref.meta["output"]["point"]
    M = lib.ref.machine(p)
    qf, _, qfc = vref.solve(M, mode, q, q + 1j * vref.CS_STEP * dq)
    k, kc = vref.kinematics(M, qf), vref.kinematics(M, qfc)
    x, Jp = k.points[point]
    J = Jp @ vref.velocity_map(M, k)
    Jc = kc.points[point][1] @ vref.velocity_map(M, kc)
    return x, J @ dq, J @ ddq + (Jc @ dq).imag / vref.CS_STEP, J


def _theta_from_meta(meta, p):
    values = {prm["name"]: float(v) for prm, v in zip(meta["parameters"], p)}
    syms = {n: sp.Symbol(n) for n in values}
    return np.array([float(sp.sympify(t["expr"], locals=syms).subs(values)) for t in meta["theta"]])


def _expected(lib, short, S, x, phi, theta_lib):
    """(expected output, error scale) from the reference State S."""
    nq = lib.ref.nq
    acc_scale = S.D_scale * 40 + S.dD_scale * float(np.max(np.abs(x["dq"]))) ** 2 * 4 + S.G_scale
    if short == "dependent_angles":
        return S.q_dep, 1.0
    if short == "mass_matrix":
        return S.D.ravel(order="F"), S.D_scale
    if short == "coriolis_matrix":
        return S.C.ravel(order="F"), S.dD_scale * float(np.max(np.abs(x["dq"])))
    if short == "mass_matrix_dot":
        return S.Ddot.ravel(order="F"), S.dD_scale * float(np.max(np.abs(x["dq"])))
    if short == "gravity_vector":
        return S.G, S.G_scale
    if short == "inverse_dynamics":
        return S.inverse_dynamics(x["ddq"]), acc_scale
    if short == "forward_dynamics":
        return S.forward_dynamics(x["tau"]), None  # compared in torque space below
    if short == "energy":
        return np.array([S.K, S.V]), S.D_scale * float(np.max(np.abs(x["dq"]))) ** 2 + S.V_scale
    if short == "base_parameters":
        return _theta_from_meta(lib.meta, x["p"]), float(np.max(np.abs(theta_lib))) or 1.0
    if short == "regressor":
        return S.inverse_dynamics(x["ddq"]), acc_scale  # Y theta, compared below
    if short == "computed_torque":
        return S.computed_torque(x["Kp"], x["Kv"], x["q_des"], x["dq_des"], x["ddq_des"]), acc_scale * 50
    if short == "sliding_mode":
        return (S.sliding_mode(x["P"], x["Ks"], phi, x["q_des"], x["dq_des"], x["ddq_des"]),
                acc_scale * 50 + float(np.max(x["Ks"])))
    if short in ("output_kinematics", "output_force"):
        x_, v_, a_, J = _output_point(lib, S.p, S.mode, S.q, S.dq, x["ddq"])
        L = S.M.length_scale
        if short == "output_force":
            return J.T @ x["F"], L * float(np.max(np.abs(x["F"]))) * 10
        vs = float(np.max(np.abs(x["dq"])))
        return (np.concatenate([x_, v_, a_, J.ravel(order="F")]),
                L * (1 + vs + float(np.max(np.abs(x["ddq"]))) + vs * vs) * 10)
    return None, None  # no reference for this function here


def test_every_function_matches_the_reference_at_consistent_states(lib):
    rng = np.random.default_rng(20240610)
    nq = lib.ref.nq
    kinds = lib.ref.dependent_kinds(_parameter_sets(lib)[0][1])
    jobs, records = [], []
    sets = _parameter_sets(lib)
    per_mode = max(1, STATES // (len(sets) * len(lib.ref.mode_values)))
    for label, p in sets:
        for s in sample_states(lib.ref, rng, p, per_mode, label):
            x = _inputs(s, rng, nq, lib.fns, lib.ref, s.mode)
            for f in lib.fns:
                # phi, or the RK4 step's h: short, so its stages stay near the sampled state
                for phi in ((0.0, 1e-3 if f["short"].startswith("rk4") else 0.05) if f["has_phi"] else (0.0,)):
                    jobs.append((f, s, x, phi))
                    records.append((f["short"], s.mode, phi, -1, x))
    results = lib.run(records)
    theta_of = {}
    for (f, s, x, phi), (st, inputs_ok, guards_ok, out, _) in zip(jobs, results):
        if f["short"] == "base_parameters" and st == 0:
            theta_of[id(s.p)] = out
    failures, states, unreferenced = [], {}, set()
    for (f, s, x, phi), (st, inputs_ok, guards_ok, out, _) in zip(jobs, results):
        where = f"{f['name']} at {s.label} mode={s.mode} q={s.q} phi={phi}"
        if not guards_ok:
            failures.append(f"{where}: wrote outside its outputs {f['outs']} (guard canary overwritten)")
        if not inputs_ok:
            failures.append(f"{where}: modified an input")
        if st != 0:
            failures.append(f"{where}: status {st} at a consistent state")
            continue
        if not np.all(np.isfinite(out)):
            failures.append(f"{where}: output {out} is not all finite (unwritten values keep a NaN sentinel)")
            continue
        if id(s) not in states:
            states[id(s)] = lib.ref.state(s.p, s.mode, s.q, s.dq)
        S = states[id(s)]
        expected, scale = _expected(lib, f["short"], S, x, phi, theta_of.get(id(s.p), np.ones(1)))
        if expected is None:
            unreferenced.add(f["name"])
            continue
        if f["short"] == "dependent_angles":
            diff = np.where(np.array(kinds) == "angle", wrap(out - expected), out - expected)
        elif f["short"] == "forward_dynamics":
            diff, scale = S.D @ (out - expected), S.D_scale * 40 + S.G_scale
        elif f["short"] == "regressor":
            Y = out.reshape(nq, -1, order="F")
            diff = Y @ theta_of[id(s.p)] - expected
        else:
            diff = out - expected
        err = float(np.max(np.abs(diff))) / scale
        if not err <= TOLERANCE_REL * 10:
            failures.append(f"{where}: relative error {err:.2e} against the reference\n  C   {out}\n  ref {expected}")
    if unreferenced:
        print(f"{lib.name}: called, checked for status and finiteness, no reference values: {sorted(unreferenced)}")
    assert not failures, f"{len(failures)} of {len(jobs)} calls wrong:\n" + "\n".join(failures[:20])


# ---------------------------------------------------------------------- error paths
def _bad_parameter_values(role):
    return {"length": [0.0, -1.0, math.nan, math.inf], "mass": [-1.0, math.nan], "inertia": [-1e-9, -math.inf],
            "offset": [math.nan, math.inf], "gravity": [math.nan, -math.inf]}[role]


def test_each_broken_rule_gives_its_status_and_leaves_the_output_alone(lib):
    rng = np.random.default_rng(7)
    nq = lib.ref.nq
    label, p = _parameter_sets(lib)[0]
    s = sample_states(lib.ref, rng, p, 1, label)[0]
    x = _inputs(s, rng, nq, lib.fns, lib.ref, s.mode)
    roles = [prm["role"] for prm in lib.meta["parameters"]]
    St = lib.status
    cases = []  # (record, expected status, what)
    for f in lib.fns:
        base = (f["short"], s.mode, 0.05, -1, x)
        for k in range(len(f["inputs"]) + len(f["outs"])):
            cases.append(((f["short"], s.mode, 0.05, k, x), St["ERR_NULL_POINTER"], f"NULL argument {k}"))
        if f["has_mode"]:
            for m in [m for m in (0, 7, -2, 2, 4, -(2 ** 31)) if m not in lib.ref.mode_values][:3]:
                cases.append(((f["short"], m, 0.05, -1, x), St["ERR_INVALID_MODE"], f"mode {m}"))
        if f["has_phi"]:
            cases.append(((f["short"], s.mode, math.nan, -1, x), St["ERR_NONFINITE_INPUT"], "phi NaN"))
            cases.append(((f["short"], s.mode, -0.1, -1, x), St["ERR_INVALID_GAIN"], "phi < 0"))
        for b, role, n in f["inputs"]:
            for i in range(n):
                if role == "params":
                    for bad in _bad_parameter_values(roles[i]):
                        y = dict(x, p=x["p"].copy())
                        y["p"][i] = bad
                        cases.append(((f["short"], s.mode, 0.05, -1, y), St["ERR_INVALID_PARAMETERS"],
                                      f"{lib.meta['parameters'][i]['name']} ({roles[i]}) = {bad}"))
                    continue
                for bad in (math.nan, math.inf, -math.inf):
                    y = dict(x, **{b: x[b].copy()})
                    y[b][i] = bad
                    cases.append(((f["short"], s.mode, 0.05, -1, y), St["ERR_NONFINITE_INPUT"], f"{b}[{i}] = {bad}"))
                if role == "gain":
                    y = dict(x, **{b: x[b].copy()})
                    y[b][i] = -1.0
                    cases.append(((f["short"], s.mode, 0.05, -1, y), St["ERR_INVALID_GAIN"], f"{b}[{i}] = -1"))
        del base
    results = lib.run([c[0] for c in cases])
    sentinel = [0x7FF4DEAD00000000 + i for i in range(64)]
    failures = []
    for (rec, want, what), (st, inputs_ok, guards_ok, _, bits) in zip(cases, results):
        where = f"{lib.meta['prefix']}_{rec[0]} with {what}"
        if st != want:
            failures.append(f"{where}: status {st}, expected {want}")
        if bits != sentinel[:len(bits)]:
            failures.append(f"{where}: wrote its output on failure")
        if not (inputs_ok and guards_ok):
            failures.append(f"{where}: touched an input or a guard")
    assert not failures, f"{len(failures)} of {len(cases)} refusals wrong:\n" + "\n".join(failures[:20])


def test_where_the_loop_cannot_close_every_function_says_so(lib):
    """States the reference cannot assemble (drawn with parameter sets whose
    loop does not close everywhere) are NOT_ASSEMBLED for every function
    that takes a configuration, outputs untouched."""
    rng = np.random.default_rng(11)
    ref, nq = lib.ref, lib.ref.nq
    p0 = _parameter_sets(lib)[0][1]
    sets = vparams.random_sets(ref, rng, p0, n_random=0, n_boundary=1)
    if not sets:
        pytest.skip(f"{lib.name}: no parameter set found whose loop fails to close somewhere")
    p = sets[0][1]
    records = []
    half = 2 * math.pi
    for _ in range(20000):
        if len(records) >= 40 * len(lib.fns):
            break
        q, mode = rng.uniform(-half, half, nq), int(rng.choice(ref.mode_values))
        try:
            ref.singularity_measure(p, mode, q)
            continue
        except Singular:
            continue
        except NotAssembled:
            pass
        s = type("S", (), {"p": p, "q": q, "dq": rng.uniform(-3, 3, nq), "ddq": rng.uniform(-9, 9, nq),
                           "tau": rng.uniform(-1, 1, nq)})
        x = _inputs(s, rng, nq, lib.fns)
        records += [(f["short"], mode, 0.05, -1, x) for f in lib.fns if f["has_mode"]]
    results = lib.run(records)
    bad = [f"{lib.meta['prefix']}_{rec[0]} mode={rec[1]} q={rec[4]['q']}: status {st}"
           for rec, (st, _, _, _, bits) in zip(records, results)
           if st != lib.status["ERR_NOT_ASSEMBLED"] or bits != [0x7FF4DEAD00000000 + i for i in range(len(bits))]]
    assert not bad, f"{len(bad)} of {len(records)} calls did not refuse a loop that cannot close:\n" + "\n".join(bad[:10])
