"""errno is unchanged by every exported function, whatever the input.

Issue 11: on newlib errno is global state, and a call where the loop cannot
close used to reach sqrt() with a negative argument (EDOM).  The call table
(tests/float/harness.py, written from each meta.json) covers every exported
function of every generated mechanism, both precisions and both forms; each
thunk zeroes errno in C right before the call and reads it right after.
"""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "float"))

import harness  # noqa: E402
import states as S  # noqa: E402
from hmgen.codegen import cbuild  # noqa: E402
from hmgen.verify.reference import Reference  # noqa: E402

REPO = harness.REPO
PRE_FIX_COMMIT = "02b84b9"  # the last commit before sqrt's argument was clamped

# Statuses an adversarial sweep must reach for a function that declares them,
# so that the sweep provably ran the paths where errno could change.  (A
# non-finite output and a singular inertia are not reachable from finite
# inputs at a checked configuration.)
MUST_REACH = {"OK", "ERR_NULL_POINTER", "ERR_INVALID_MODE", "ERR_INVALID_PARAMETERS", "ERR_NONFINITE_INPUT",
              "ERR_INVALID_GAIN", "ERR_NOT_ASSEMBLED", "ERR_SINGULAR"}


@pytest.fixture(scope="module", params=harness.mechanisms())
def h(request):
    if not harness.is_generated(request.param):
        pytest.skip(f"{request.param} is registered but not generated: run `make derive`")
    return harness.Harness(request.param)


@pytest.fixture(scope="module")
def sweep_states(h):
    """Valid, near-singular, singular and not-assembled states of every
    parameter set (the boundary sets provide the last three)."""
    rng = np.random.default_rng(11)
    ref = Reference(h.meta)
    out = []
    for label, p in S.parameter_sets(h.meta, rng, n_random=1, n_boundary=2):
        out += S.valid_states(ref, rng, p, label, 3)
        out += S.boundary_states(ref, rng, p, label, 2)
        out += S.not_assembled_states(ref, rng, p, label, 2)
    kinds = {s.kind for s in out}
    assert {"valid", "near_singular", "singular", "not_assembled"} <= kinds, (
        f"{h.prefix}: the sweep has no {sorted({'valid', 'near_singular', 'singular', 'not_assembled'} - kinds)} "
        "state; the boundary parameter sets did not provide one")
    return out


def _bad_parameter_vectors(meta, p):
    """p with one entry made invalid for its role (and non-finite)."""
    out = []
    for i, s in enumerate(meta["parameters"]):
        for v in (np.nan, np.inf, -np.inf):
            out.append((f"p[{s['name']}]={v}", i, v))
        if s["role"] == "length":
            out += [(f"p[{s['name']}]=0", i, 0.0), (f"p[{s['name']}]<0", i, -abs(p[i]))]
        elif s["role"] in ("mass", "inertia"):
            out.append((f"p[{s['name']}]<0", i, -1.0))
    return out


def _cases(h, entry, sweep, rng):
    """(label, p, mode, inputs, null_arg) for one entry."""
    cases = []
    for s in sweep:
        vals = S.input_values(entry, s, rng)
        cases.append((f"{s.kind} {s.label} mode={s.mode:+d}", s.p, s.mode, h.pack(entry.key, vals), -1))
    base = next(s for s in sweep if s.kind == "valid")
    x0 = h.pack(entry.key, S.input_values(entry, base, rng))
    for j in range(x0.size):
        for v in (np.nan, np.inf, -np.inf, 1e30, -1e30, 1e-40):
            x = x0.copy()
            x[j] = v
            cases.append((f"in[{j}]={v}", base.p, base.mode, x, -1))
    for label, i, v in _bad_parameter_vectors(h.meta, base.p):
        p = base.p.copy()
        p[i] = v
        cases.append((label, p, base.mode, x0, -1))
    for mode in S.bad_modes(h.meta):
        cases.append((f"mode={mode}", base.p, mode, x0, -1))
    if entry.form == "ws":
        cases.append(("workspace=NULL", base.p, base.mode, x0, harness.NULL_WORKSPACE))
    off = 0
    for a in entry.inputs:
        if a.role in ("gain", "phi"):
            for k in range(a.slots):
                x = x0.copy()
                x[off + k] = -1.0
                cases.append((f"{a.name}[{k}]<0", base.p, base.mode, x, -1))
        off += a.slots
    for j, a in enumerate(entry.args):
        if a.pointer:
            cases.append((f"{a.name}=NULL", base.p, base.mode, x0, j))
    return cases


def test_call_table_covers_every_exported_symbol(h):
    # The thunks (hm_*) do not change which library symbols are visible.
    exported = {s for s in harness.exported_symbols(h.so) if not s.startswith("hm_")}
    assert exported == h.covered_symbols(), (
        f"exported but not called: {sorted(exported - h.covered_symbols())}; "
        f"called but not exported: {sorted(h.covered_symbols() - exported)}")


def test_errno_unchanged_by_every_function_whatever_the_input(h, sweep_states):
    rng = np.random.default_rng(5)
    bad, reached, ncalls = [], {}, 0
    for key, entry in h.entries.items():
        for label, p, mode, x, null_arg in _cases(h, entry, sweep_states, rng):
            st, _, err = h.call(key, p, mode, x, null_arg)
            ncalls += 1
            reached.setdefault(key, set()).add(h.status_name.get(st, st))
            if err != 0:
                bad.append(f"{entry.symbol} [{label}]: status {st}, errno {err} ({errno.errorcode.get(err, '?')})")
    assert not bad, f"{len(bad)} of {ncalls} calls changed errno:\n" + "\n".join(bad[:30])
    missing = []
    for key, entry in h.entries.items():
        declared = {f["name"]: f["statuses"] for f in h.meta["functions"]}[entry.function]
        want = set(declared) & MUST_REACH
        if entry.form in ("model", "ws") and not entry.has_mode:
            want.discard("ERR_INVALID_MODE")  # only through model_init, which the model form calls
        if "inverse_kinematics" in entry.function or "servo_angle" in entry.function:
            # Singular IK is a target at exactly full stretch, which random states
            # do not hit; tests/c/test_inverse_kinematics.py drives those targets.
            want.discard("ERR_SINGULAR")
        if not want <= reached[key]:
            missing.append(f"{entry.symbol}: never returned {sorted(want - reached[key])}")
    assert not missing, "the sweep did not reach every path:\n" + "\n".join(missing)


def test_status_message_and_model_init_leave_errno_unchanged(h, sweep_states):
    p = next(s for s in sweep_states if s.kind == "valid").p
    mode = S.mode_values(h.meta)[0]
    for prec in h.meta["precisions"]:
        for code in [*range(-40, 10), -(2**31), 2**31 - 1]:
            ok, err = h.status_message(prec, code)
            assert ok and err == 0, f"{h.prefix}_status_message ({prec}) of {code}: non-empty={ok}, errno {err}"
        for label, i, v in _bad_parameter_vectors(h.meta, p):
            q = p.copy()
            q[i] = v
            st, err = h.model_init(prec, q, mode)
            assert err == 0, f"{h.prefix}_model_init ({prec}) with {label}: errno {err}"
        for null_arg in (0, 1):
            st, err = h.model_init(prec, p, mode, null_arg)
            assert st == h.status["ERR_NULL_POINTER"] and err == 0, (prec, null_arg, st, err)


def _git_show(commit, path, dest):
    r = subprocess.run(["git", "-C", str(REPO), "show", f"{commit}:{path}"], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"git history not available ({commit}:{path}): {r.stderr.decode(errors='replace').strip()}")
    dest.write_bytes(r.stdout)


def _probe(exe, p, mode, q):
    out = subprocess.run([str(exe), str(mode), repr(float(q[0])), repr(float(q[1])), *map(repr, map(float, p))],
                         capture_output=True, text=True, check=True).stdout.split()
    return int(out[0]), int(out[1])


def test_errno_check_detects_the_pre_fix_library(tmp_path):
    """The check can fail: at 02b84b9, dependent_angles at a configuration
    that does not assemble returned NOT_ASSEMBLED and left errno = EDOM."""
    old = tmp_path / "old"
    old.mkdir()
    names = subprocess.run(["git", "-C", str(REPO), "ls-tree", "--name-only", PRE_FIX_COMMIT, "generated/"],
                           capture_output=True, text=True)
    if names.returncode != 0:
        pytest.skip(f"git history not available: {names.stderr.strip()}")
    for path in names.stdout.split():
        if path.endswith((".c", ".h")):
            _git_show(PRE_FIX_COMMIT, path, old / Path(path).name)
    probe = REPO / "tests" / "float" / "errno_probe.c"
    exe = cbuild.compile_shared([*sorted(old.glob("*.c")), probe], tmp_path / "probe_old", include=[old],
                                    flags=("strict",))
    h = harness.Harness("fivebar")
    meta = h.meta
    ref = Reference(meta)
    rng = np.random.default_rng(3)
    sets = S.parameter_sets(meta, rng, n_random=0, n_boundary=1)
    label, p = next((lab, p) for lab, p in sets if lab.startswith("boundary"))
    (s,) = S.not_assembled_states(ref, rng, p, label, 1)[:1]
    nok = meta["status"]["ERR_NOT_ASSEMBLED"]
    assert _probe(exe, s.p, s.mode, s.q) == (nok, errno.EDOM)
    st, _, err = h.call(("dependent_angles", "double", "flat"), s.p, s.mode, s.q)
    assert (st, err) == (nok, 0)
