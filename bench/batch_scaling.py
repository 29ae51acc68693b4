"""Time per state of the batch API against n, from 1 to 1e6 states.

    python -m hmgen.bench.batch_scaling [--mechanism NAME] [--out DIR] [--quick] [--mj-inverse-ns NS]

Builds ``build/batch_scaling_<p>`` (bench/csrc/batch_scaling.c, linked
against ``build/lib<p>.so``), draws consistent, non-singular states
(:func:`bench.harness.make_states`) and prints, per n, the median CPU time
per state of each batch function and of a C loop of scalar
``<p>_inverse_dynamics`` calls over the same states, measured in one
process.  Writes ``DIR/batch_scaling.json`` and ``DIR/batch_scaling.md``.

Times are thread CPU time (the harness's clock), so a busy machine shows
less in them than in wall-clock time, though a sibling hyperthread still
slows them: compare the columns of one run, not runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from hmgen.codegen import cbuild

from .harness import make_states

CSRC = Path(__file__).resolve().parent / "csrc" / "batch_scaling.c"
NS = (1, 10, 100, 1_000, 10_000, 100_000, 1_000_000)
KERNELS = ("inverse_dynamics", "forward_dynamics", "mass_matrix", "regressor", "scalar_inverse_dynamics")


def build(name: str) -> Path:
    """Compile the harness for mechanism ``name`` next to its library."""
    paths = cbuild.paths(name)
    if not paths.lib.exists():
        raise FileNotFoundError(f"{paths.lib} does not exist; run `make lib`")
    exe = paths.lib.parent / f"batch_scaling_{name}"
    cmd = [cbuild.cc(), *cbuild.FLAGS["strict"], f'-DHM_PLANT_HEADER="{name}_plant.h"',
           f'-DHM_BATCH_HEADER="{name}_batch.h"', f"-I{paths.generated}", "-o", str(exe), str(CSRC),
           f"-L{paths.lib.parent}", f"-l{name}", "-Wl,-rpath,$ORIGIN", *cbuild.FLAGS["libs"]]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"compile failed: {' '.join(cmd)}\n{r.stderr}")
    return exe


def states_file(name: str, path: Path, n: int = 1024) -> Path:
    import numpy as np

    from hmgen.runtime.binding import Library
    from hmgen.verify import parameters as VP
    from hmgen.verify.library import load_meta

    paths = cbuild.paths(name)
    meta = load_meta(paths.meta)
    files = VP.files_for(cbuild.REPO / "params", name)
    if not files:
        raise FileNotFoundError(f"no params/*.toml declares mechanism = {name!r}")
    p = VP.load(files[0], meta)
    lib = Library(paths.lib, paths.meta)
    st = make_states(lib, p, n=n, mechanism=name)
    rows = st.rows[:, :4 * lib.nq]
    np.concatenate([[float(len(rows))], st.p, rows.ravel()]).astype("<f8").tofile(path)
    return path


def run(name: str, per_trial: int, trials: int, ns=NS) -> dict:
    exe = build(name)
    f = states_file(name, exe.with_suffix(".states"))
    r = subprocess.run([str(exe), str(f), str(per_trial), str(trials), *map(str, ns)], capture_output=True,
                       text=True, check=True)
    raw = json.loads(r.stdout)
    if raw["failed"]:
        raise RuntimeError(f"{raw['failed']} timed states failed; the harness's states must all be valid")
    med = {k: [statistics.median(t) for t in raw[k]] for k in KERNELS}
    return {"mechanism": name, "isa": raw["isa"], "ns": raw["ns"], "per_trial": per_trial, "trials": trials,
            "median_ns_per_state": med, "raw": {k: raw[k] for k in KERNELS}}


def table(res: dict, mj_inverse_ns: float | None = None) -> str:
    med = res["median_ns_per_state"]
    head = ["n", "inverse dynamics", "forward dynamics", "mass matrix", "regressor", "scalar ID loop",
            "ID speed-up"]
    if mj_inverse_ns:
        head.append("x mj_inverse")
    lines = [f"Batch API of `{res['mechanism']}` ({res['isa']} clone), ns per state (median of {res['trials']} "
             "trials, thread CPU time):", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, n in enumerate(res["ns"]):
        row = [f"{n:,}"] + [f"{med[k][i]:.1f}" for k in KERNELS] + [f"{med['scalar_inverse_dynamics'][i] / med['inverse_dynamics'][i]:.1f}x"]
        if mj_inverse_ns:
            row.append(f"{mj_inverse_ns / med['inverse_dynamics'][i]:.0f}x")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def measure(quick: bool, name: str | None = None) -> dict:
    """The rows ``python -m hmgen.bench`` prints in BENCHMARKS.md's batch section."""
    name = name or cbuild.default_mechanism()
    per_trial, trials = (20_000, 3) if quick else (1_000_000, 7)
    res = run(name, per_trial, trials, NS[:5] if quick else NS)
    med = res["median_ns_per_state"]
    rows = []
    for i, n in enumerate(res["ns"]):
        row = {"n": f"{n:,}"}
        row.update({k.replace("_", " "): f"{med[k][i]:.1f}" for k in KERNELS})
        row["ID speed-up"] = f"{med['scalar_inverse_dynamics'][i] / med['inverse_dynamics'][i]:.1f}x"
        rows.append(row)
    text = (f"`{name}_batch_*` ({res['isa']} clone picked at load time), ns per state, median of {trials} trials "
            f"of {per_trial:,} states each (thread CPU time; `bench/batch_scaling.py` drives the C harness "
            f"`bench/csrc/batch_scaling.c`). "
            "`scalar inverse dynamics` is the same states through the scalar call in a loop.")
    return {"text": text, "rows": rows, "raw": res}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hmgen.bench.batch_scaling", description=__doc__.splitlines()[0])
    ap.add_argument("--mechanism", default=cbuild.default_mechanism())
    ap.add_argument("--out", type=Path, default=cbuild.REPO / "out" / "bench")
    ap.add_argument("--quick", action="store_true", help="fewer states per trial and trials (a smoke run)")
    ap.add_argument("--mj-inverse-ns", type=float, help="MuJoCo mj_inverse time per call [ns], for a ratio column")
    args = ap.parse_args(argv)
    if args.mechanism not in cbuild.mechanisms():
        print(f"batch_scaling: unknown mechanism {args.mechanism!r}", file=sys.stderr)
        return 2
    per_trial, trials = (20_000, 3) if args.quick else (1_000_000, 7)
    res = run(args.mechanism, per_trial, trials, NS[:5] if args.quick else NS)
    md = table(res, args.mj_inverse_ns)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "batch_scaling.json").write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    (args.out / "batch_scaling.md").write_text(md, encoding="utf-8")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
