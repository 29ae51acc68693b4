"""The paper scenario through FMUs against hmgen's own loop: figure and table.

    python -m hmgen.fmi.paper_figure --out docs/fmi_paper_cosimulation.png

Builds the five-bar plant FMU and one controller FMU per sampled case of
``paper``, runs each pair in :mod:`hmgen.fmi.master` over the whole horizon,
runs the same case in hmsim, and prints every case's Sec. 4 metrics from
both with their relative difference (markdown).  The figure shows the
tracking errors of two cases from both loops and their difference.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

import hmgen

from .fmu import build_fmu
from .master import closed_loop

SHOWN = ("ct_estimated_matched", "smc_estimated_boundary_layer", "adaptive_estimated_projected")
METRICS = ("rms_error", "rms_torque", "chattering")


def runs(cache_dir=None):
    from hmgen.sim.cloop import Run

    sc = hmgen.load_scenario(hmgen.scenario_path("paper"))
    loop = hmgen.open_loop(mechanism="fivebar")
    out = {}
    with tempfile.TemporaryDirectory() as d:
        plant = build_fmu("fivebar", Path(d) / "plant.fmu", scenario="paper", cache_dir=cache_dir)
        for case in sc.cases:
            if case.control != "sampled":
                continue
            ctrl = build_fmu("fivebar", Path(d) / f"{case.name}.fmu", scenario="paper", controller=case.controller,
                             case=case.name, cache_dir=cache_dir)
            tr = closed_loop(plant, ctrl, sc.q_names, sc.trajectory.evaluate, sc.dt, sc.nsteps)
            if not tr.complete:
                raise RuntimeError(f"{case.name}: {tr.message}")
            fmu_run = Run(case=case.name, t=tr.t, x=tr.x, xdes=tr.xdes, tau=tr.tau,
                          qdep=np.full((len(tr.t), sc.ndep), np.nan), complete=True)
            out[case] = (fmu_run, loop.run_case(sc, case))
    return sc, out


def table(results) -> str:
    from hmgen.sim.metrics import run_statistics

    lines = ["| case | metric | FMUs | hmgen loop | largest relative difference |", "|---|---|---|---|---|"]
    for case, (a, b) in results.items():
        sa, sb = run_statistics(a), run_statistics(b)
        for m in METRICS:
            x, y = np.asarray(sa[m]), np.asarray(sb[m])
            rel = float(np.max(np.abs(x - y) / np.abs(y)))
            lines.append(f"| {case.name} | {m} | {' / '.join(f'{v:.4g}' for v in x)} | "
                         f"{' / '.join(f'{v:.4g}' for v in y)} | {rel:.1e} |")
    return "\n".join(lines)


def figure(sc, results, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [(c, r) for c, r in results.items() if c.name in SHOWN]
    fig, axes = plt.subplots(2, len(shown), figsize=(6 * len(shown), 6), sharex=True, squeeze=False)
    for j, (case, (a, b)) in enumerate(shown):
        ax, tx = axes[0, j], axes[1, j]
        every = 400  # markers: the loop's samples would hide the lines
        for i, q in enumerate(sc.q_names):
            ax.plot(a.t, a.error[:, i] * 1e3, lw=1.2, label=f"e{i + 1} ({q}), FMUs in FMPy")
            ax.plot(b.t[::every], b.error[::every, i] * 1e3, "o", ms=3, mfc="none", label=f"e{i + 1}, hmgen C loop")
            tx.plot(a.t, a.tau[:, i], lw=1.2, label=f"tau{i + 1}, FMUs")
            tx.plot(b.t[::every], b.tau[::every, i], "o", ms=3, mfc="none", label=f"tau{i + 1}, hmgen C loop")
        dq = float(np.max(np.abs(a.x - b.x)))
        dtau = float(np.max(np.abs(a.tau - b.tau)))
        ax.set_title(f"{case.label or case.name}\nmax |x_FMU - x_loop| = {dq:.1e}, max |tau diff| = {dtau:.1e} "
                     f"over {len(a.t)} samples", fontsize=9)
        ax.set_ylabel("tracking error q - q_des [mrad]")
        ax.legend(fontsize=7, ncol=2)
        tx.set_xlabel("t [s]")
        tx.set_ylabel("torque [N m]")
        tx.legend(fontsize=7, ncol=2)
    fig.suptitle("Paper scenario (Yu 2006, Sec. 4): plant FMU + controller FMU (FMI 2.0 CS, FMPy) vs hmgen's loop")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110, metadata={"Software": None})
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hmgen.fmi.paper_figure", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--cache", help="object cache folder")
    args = ap.parse_args(argv)
    sc, results = runs(args.cache)
    figure(sc, results, Path(args.out))
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
