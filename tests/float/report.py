"""Write the measured tables of docs/float.md.

    .venv/bin/python tests/float/report.py            # print the tables
    .venv/bin/python tests/float/report.py --write    # refresh docs/float.md

Each table sits between ``<!-- begin: NAME -->`` and ``<!-- end: NAME -->``
in docs/float.md; --write replaces only those blocks, so the prose around
them is edited by hand.  Takes a minute or two (more states than the tests).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import closed_loop as L  # noqa: E402
import compare as C  # noqa: E402
import harness  # noqa: E402

DOC = harness.REPO / "docs" / "float.md"
SEED = 20260


def _fmt(x: float) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.1e}"


def verification_table(prefix: str, n_valid: int, n_near: int) -> str:
    h = harness.Harness(prefix)
    rng = np.random.default_rng(SEED)
    sts = C.verification_states(h.meta, rng, n_valid=n_valid, n_near=n_near, n_random=4, n_boundary=2)
    pts = C.run(h, sts, rng)
    tol32 = h.meta["precisions"]["float"]["singularity_tol"]
    near_hi = 5 * tol32
    lines = [f"**{prefix}**: {len(sts)} states on the float grid ({sum(s.kind == 'accept' for s in sts)} above "
             f"the float threshold {tol32:g}, {sum(s.kind == 'refuse' for s in sts)} between it and the double "
             f"threshold); parameter sets: {', '.join(sorted({s.label for s in sts}))}.", "",
             f"| function | compared | worst rel. error, measure >= {near_hi:g} | worst rel. error, measure "
             f"< {near_hi:g} | worst K needed | K bound (op_count / 2) |",
             "|---|---|---|---|---|---|"]
    for label, _, _ in C.variants(h):
        ok = [pt for pt in pts if pt.function == label and pt.both_ok]
        far = [pt.rel for pt in ok if pt.state.measure >= near_hi]
        near = [pt.rel for pt in ok if pt.state.measure < near_hi]
        lines.append(f"| {label} | {len(ok)} | {_fmt(max(far, default=np.nan))} | "
                     f"{_fmt(max(near, default=np.nan))} | {max((pt.ratio for pt in ok), default=0.0):.2f} | "
                     f"{C.k_bound(h, label.split()[0]):g} |")
    refused = [pt for pt in pts if pt.state.kind == "refuse" and pt.guarded]
    sing = [pt for pt in refused if pt.st32 == h.status["ERR_SINGULAR"]]
    na = [pt for pt in refused if pt.st32 == h.status["ERR_NOT_ASSEMBLED"]]
    other = len(refused) - len(sing) - len(na)
    lines += ["", f"Statuses: {len(C.status_disagreements(h, pts))} disagreements where both should accept; "
              f"below the float threshold {len(refused)} calls, {len(sing)} ERR_SINGULAR, {len(na)} "
              f"ERR_NOT_ASSEMBLED (largest measure {max((pt.state.measure for pt in na), default=0):.1e}), "
              f"{other} other; bound violations: {len(C.bound_problems(h, pts))}."]
    return "\n".join(lines)


def closed_loop_table() -> str:
    loop = L.Loop()
    rows = L.compare_cases(loop)
    names = loop.meta["q_ind"]
    lines = ["| case | controller's inputs | joint | rms e, double [mrad] | rms e, float [mrad] | relative "
             "difference | max abs(e_float - e_double) [mrad] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        for i, qn in enumerate(names):
            lines.append(f"| {r.case.label} | {r.variant} | {qn} | {r.rms_double[i] * 1e3:.4g} | "
                         f"{r.rms_float[i] * 1e3:.4g} | {r.rel_diff[i]:.1e} | {r.max_traj_diff[i] * 1e3:.1e} |")
    worst = max(float(np.max(r.rel_diff)) for r in rows)
    lines += ["", f"Worst relative difference of the RMS error: {worst:.1e} (target: 5 %)."]
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str) -> str:
    pat = re.compile(rf"(<!-- begin: {re.escape(name)} -->\n).*?(<!-- end: {re.escape(name)} -->)", re.S)
    if not pat.search(text):
        raise KeyError(f"{DOC}: no block '<!-- begin: {name} -->' ... '<!-- end: {name} -->'")
    return pat.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"replace the blocks in {DOC}")
    ap.add_argument("--states", type=int, default=10, help="valid states per mode per parameter set")
    ap.add_argument("--near", type=int, default=5, help="bisections to the boundary per mode per boundary set")
    args = ap.parse_args(argv)
    done, skipped = [], []
    for m in harness.mechanisms():
        if harness.is_generated(m) and C.S.given_sets(harness.load_meta(m)):
            done.append(verification_table(m, args.states, args.near))
        else:
            skipped.append(m)
    if skipped:
        done.append(f"Not measured (not generated, or no parameter file in params/): {', '.join(skipped)}.")
    blocks = {"verification": "\n\n".join(done), "closed-loop": closed_loop_table()}
    if not args.write:
        for name, body in blocks.items():
            print(f"## {name}\n\n{body}\n")
        return 0
    text = DOC.read_text(encoding="utf-8")
    for name, body in blocks.items():
        text = replace_block(text, name, body)
    DOC.write_text(text, encoding="utf-8")
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
