"""States, the C timing harness, the machine description and the
derivation-cost measurement.

Every timing here is wall-clock on a shared machine: each kernel is timed in
several repeats and reported as median with min/max and the interquartile
range, so a reader can see how noisy a number is.
"""

from __future__ import annotations

import json
import platform
import re
import shlex
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import tomllib

import numpy as np

from hmgen.codegen import cbuild

REPO = Path(__file__).resolve().parent.parent
BUILD = REPO / "build"
GENERATED = REPO / "generated" / "fivebar"
CSRC = Path(__file__).resolve().parent / "csrc"
# The flags every harness of ours builds with (codegen/cbuild.py owns them).
CFLAGS = cbuild.FLAGS["strict"]
SCENARIO = REPO / "sim" / "scenarios" / "paper.toml"
# Blocks of one state row, nq values each (the order of BENCH_ROW in bench/csrc/bench_c.c).
ROW_BLOCKS = ("q", "dq", "ddq", "tau", "q_des", "dq_des", "ddq_des")


def scenario_gains(path: Path = SCENARIO) -> dict:
    """Kp, Kv (computed torque), P, Ks, phi (sliding mode) of a scenario."""
    doc = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    ct, sm = doc["controller"]["computed_torque"], doc["controller"]["sliding_mode"]
    return {"Kp": ct["Kp"], "Kv": ct["Kv"], "P": sm["P"], "Ks": sm["Ks"], "phi": float(sm.get("phi", 0.0))}


@dataclass(frozen=True)
class States:
    """``n`` consistent, non-singular states of mode +1 for parameters ``p``.

    rows : (n, 7 nq) blocks ROW_BLOCKS; q34 : (n, ndep) the dependent
    coordinates; gains : the controllers' gains (:func:`scenario_gains`).
    """

    p: np.ndarray
    rows: np.ndarray
    q34: np.ndarray
    gains: dict | None = None

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def nq(self) -> int:
        return self.rows.shape[1] // len(ROW_BLOCKS)

    def _block(self, i, k):
        return self.rows[i, k * self.nq:(k + 1) * self.nq]

    def q(self, i):
        return self._block(i, 0)

    def dq(self, i):
        return self._block(i, 1)

    def ddq(self, i):
        return self._block(i, 2)

    def tau(self, i):
        return self._block(i, 3)

    def des(self, i):
        return self._block(i, 4), self._block(i, 5), self._block(i, 6)

    def write(self, path: Path) -> Path:
        """The raw double file bench_c reads: n, p, Kp, Kv, P, Ks, phi, rows."""
        g = self.gains or scenario_gains()
        gains = [np.asarray(g[k], float).reshape(self.nq) for k in ("Kp", "Kv", "P", "Ks")]
        np.concatenate([[float(self.n)], self.p, *gains, [float(g["phi"])], self.rows.ravel()]).astype("<f8").tofile(path)
        return path


def table1_states(lib, n: int) -> States:
    """The benchmark's states: :func:`make_states` at Table 1's parameters
    (every run of the benchmark, and its continuity child, times these)."""
    from hmgen.verify import parameters as vparams

    meta = json.loads(cbuild.paths().meta.read_text(encoding="utf-8"))
    return make_states(lib, vparams.load(REPO / "params" / "table1.toml", meta), n)


def make_states(lib, p, n: int = 1024, seed: int = 20060101, min_measure: float = 0.2,
                mechanism: str | None = None) -> States:
    """Draw n states of ``mechanism`` (default: the registry's first): each
    angle over the full turn (a slider over +-its length scale), velocities
    ~ N(0, 2), accelerations ~ N(0, 10), torques ~ N(0, 0.5), desired values
    near the state.  A state is kept only if the independent reference
    (verify/) puts every dyad at least ``min_measure`` from its singularity
    and the library assembles it and runs forward dynamics, so no timed call
    takes an error path or a badly conditioned one."""
    import json

    from hmgen.verify.reference import NotAssembled, Reference, Singular
    from hmgen.verify.sampling import coordinate_ranges

    ref = Reference(json.loads(cbuild.paths(mechanism).meta.read_text(encoding="utf-8")))
    nq = ref.nq
    half = np.array(coordinate_ranges(ref, p)) / 2  # one turn per angle
    rng = np.random.default_rng(seed)
    rows, q34s = [], []
    while len(rows) < n:
        q = rng.uniform(-half, half)
        try:
            if ref.singularity_measure(p, 1, q) < min_measure:
                continue
        except (NotAssembled, Singular):
            continue
        try:
            q34 = lib.dependent_angles(p, 1, q)
        except Exception:  # not assembled or singular: not a state we time
            continue
        dq, ddq, tau = rng.normal(0, 2, nq), rng.normal(0, 10, nq), rng.normal(0, 0.5, nq)
        lib.forward_dynamics(p, 1, q, dq, tau)
        qdes, dqdes, ddqdes = q + rng.normal(0, 0.01, nq), dq + rng.normal(0, 0.1, nq), rng.normal(0, 10, nq)
        rows.append(np.concatenate([q, dq, ddq, tau, qdes, dqdes, ddqdes]))
        q34s.append(q34)
    return States(np.asarray(p, float), np.array(rows), np.array(q34s), scenario_gains())


def stats(samples) -> dict:
    """median, min, max, q25, q75 of a list of per-call times [ns]."""
    a = np.asarray(samples, float)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "q25": float(np.percentile(a, 25)), "q75": float(np.percentile(a, 75)), "repeats": int(a.size)}


def run_c_harness(exe: Path, states: States, repeats: int, calls: int) -> dict:
    """Run one bench_c binary; returns {kernel: stats} in ns per call."""
    with tempfile.TemporaryDirectory() as tmp:
        f = states.write(Path(tmp) / "states.bin")
        out = subprocess.run([str(exe), str(f), str(repeats), str(calls)], check=True, capture_output=True,
                             text=True).stdout
    raw = json.loads(out)
    return {k: stats(v) for k, v in raw.items() if isinstance(v, list)}


# The clock of every Python-side timing: this thread's CPU time, as the C
# harnesses use (time spent descheduled on a shared machine is not counted).
PYTHON_CLOCK = "thread CPU time"


def time_python(fn, states: States, repeats: int, calls: int) -> dict:
    """ns per call of fn(i) cycling over the states, median of repeats."""
    fn(0)
    samples = []
    n = states.n
    for _ in range(repeats):
        t0 = time.thread_time_ns()
        for c in range(calls):
            fn(c % n)
        samples.append((time.thread_time_ns() - t0) / calls)
    return stats(samples)


def file_hash(path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --------------------------------------------------------------------------- machine
def machine(cc: str = "cc") -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        ccv = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        ccv = "unknown"
    try:
        import os

        ncpu, load = os.cpu_count(), os.getloadavg()
    except OSError:
        ncpu, load = None, None
    return {"cpu": cpu, "cores": ncpu, "load_average_at_start": load, "compiler": ccv,
            "cflags": " ".join(CFLAGS), "python": platform.python_version(), "platform": platform.platform()}


def tool_versions() -> dict:
    from importlib import metadata

    out = {}
    for t in ("sympy", "casadi", "numpy", "mujoco"):
        try:
            out[t] = metadata.version(t)
        except metadata.PackageNotFoundError:
            out[t] = None
    return out


# --------------------------------------------------------------------------- derivation
def derivation_cost(quick: bool, cc: str = "cc") -> dict:
    """Seconds for `make derive` by stage, and for compiling the library.

    The stages come from codegen.generate (in-process; quick mode) or from
    ``python -m hmgen.codegen --timings-json`` in a subprocess, whose wall time
    also counts interpreter start-up and imports (full mode).  The compile is
    the $(LIB) rule of the top Makefile on the regenerated sources.
    """
    import sys

    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        gen = Path(tmp) / "generated"
        if quick:
            from hmgen.codegen.generate import generate
            from hmgen.derive.mechanisms.fivebar import FIVEBAR

            t0 = time.perf_counter()
            info = generate(FIVEBAR, "derive/mechanisms/fivebar.py", gen, quiet=True)
            res["wall"] = time.perf_counter() - t0
            res["how"] = "in-process codegen.generate (quick mode)"
        else:
            tj = Path(tmp) / "timings.json"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "hmgen.codegen", "--out", str(gen), "--timings-json", str(tj),
                            "--quiet"], check=True, cwd=REPO)
            res["wall"] = time.perf_counter() - t0
            info = json.loads(tj.read_text())
            res["how"] = "python -m hmgen.codegen --timings-json (subprocess, wall includes start-up)"
        res["stages"] = info["timings"]
        res["operations"] = info["operations"]
        res["identical_to_committed"] = all(
            (gen / f.name).read_bytes() == f.read_bytes() for f in GENERATED.iterdir() if f.is_file())
        cmd = [cc, *CFLAGS, *cbuild.FLAGS["shared"], "-o", str(Path(tmp) / "lib.so"),
               *sorted(str(s) for s in gen.glob("*.c")), *cbuild.FLAGS["libs"]]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True)
        res["compile"] = time.perf_counter() - t0
        res["compile_cmd"] = " ".join(shlex.quote(c) for c in cmd).replace(tmp, "$TMP")
    res["total"] = res["wall"] + res["compile"]
    return res


# --------------------------------------------------------------------------- op counts
_CALL = re.compile(r"\b(sin|cos|atan2|sqrt|casadi_sq|fabs|exp|log|pow|tan|acos|asin)\(")


def body_operation_counts(cg_name: str | None = None, source: Path | None = None,
                          mechanism: str | None = None) -> dict:
    """Count the operations of one CasADi body (default: inverse dynamics of
    ``mechanism``, by default the registry's first) by kind.

    Finds the static casadi_fN the exported wrapper forwards to and counts,
    over its assignment lines: calls of sin/cos/atan2/sqrt/... (casadi_sq is
    one multiplication), and the binary + - * / of the remaining
    expressions.  Loads (``a01=arg[0]? arg[0][13] : 0``) and constants are
    not counted.
    """
    paths = cbuild.paths(mechanism)
    cg_name = cg_name or f"{paths.name}_cg_inverse_dynamics"
    if source is None:  # the bodies' file: <p>_bodies.inc today, <p>_model.c before
        source = next(f for f in (paths.generated / f"{paths.name}_bodies.inc",
                                  paths.generated / f"{paths.name}_model.c") if f.exists())
    text = source.read_text()
    m = re.search(r"int %s\(const casadi_real\*\* arg.*?\{\s*return (casadi_f\d+)\(" % re.escape(cg_name), text,
                  re.S)
    if not m:
        raise ValueError(f"{cg_name} not found in {source}")
    fn = m.group(1)
    start = text.index(f"static int {fn}(")
    end = text.index("\n}\n", start)
    body = text[start:end]
    counts = {k: 0 for k in ("sin", "cos", "atan2", "sqrt", "casadi_sq", "add_sub", "mul", "div", "other_call")}
    last: dict = {}       # temporary -> the expression last assigned to it
    denominators: dict = {}
    for line in body.splitlines():
        line = line.strip()
        if not re.match(r"a\d+=", line):
            continue
        lhs, rhs = line.split("=", 1)
        rhs = rhs.rstrip(";")
        for d in re.findall(r"/(a\d+|\d[\d.e+-]*)\)", rhs):
            key = last.get(d, d)
            denominators[key] = denominators.get(key, 0) + 1
        last[lhs] = re.sub(r"arg\[0\]\? arg\[0\]\[(\d+)\] : 0", r"p[\1]", rhs)
        if "arg[" in line:
            continue
        for name in _CALL.findall(rhs):
            counts[name if name in counts else "other_call"] += 1
        bare = _CALL.sub("(", rhs)
        bare = re.sub(r"\d\.?\d*e[-+]\d+", "1", bare)  # exponents of constants are not operators
        counts["add_sub"] += len(re.findall(r"(?<=[\w)])\s*[-+]\s*(?=[\w(])", bare))
        counts["mul"] += bare.count("*")
        counts["div"] += bare.count("/")
    counts["function"] = fn
    counts["source"] = source.name
    # Divisions grouped by the expression divided by (constants as written):
    # many divisions by one value can become one reciprocal and multiplications.
    counts["div_by"] = sorted(denominators.items(), key=lambda kv: -kv[1])[:6]
    return counts


# --------------------------------------------------------------------------- profile
def callgrind_profile(states: States, kernel: str = "k_inverse_dynamics", calls: int = 2000) -> dict | None:
    """Instructions per call by function (callgrind, self cost) inside one
    harness kernel of build/bench_c_raw; None if valgrind is not installed."""
    import shutil

    if not shutil.which("valgrind") or not shutil.which("callgrind_annotate"):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        sf = states.write(Path(tmp) / "states.bin")
        out = Path(tmp) / "cg.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect={kernel}",
                        str(BUILD / "bench_c_raw"), str(sf), "1", str(calls)], check=True, capture_output=True)
        text = subprocess.run(["callgrind_annotate", "--inclusive=no", str(out)], check=True, capture_output=True,
                              text=True).stdout
    ncalls = 2 * calls  # warm-up round + one timed round
    rows = []
    for m in re.finditer(r"^\s*([\d,]+) \(\s*[\d.]+%\)\s+(\S+?):(\S+) \[", text, re.M):
        rows.append((m.group(3), int(m.group(1).replace(",", "")) / ncalls))
    total = sum(v for _, v in rows)
    return {"kernel": kernel, "instructions_per_call": total, "by_function": rows}
