"""An animated GIF of a simulation run: the links, the output point's path,
and both motors' torques with a moving cursor.

    python -m hmgen.sim.animate out/sevenbar --case smc_estimated --out anim.gif

Reads the run folder that ``python -m hmgen.sim run`` writes (metrics.json for
the mechanism, plant parameters and mode; trajectories.npz for the motion
and torques).  The dependent coordinates are recomputed with the library
from the recorded independent ones; the drawing uses the geometry record of
the library's meta.json (sim/figures.py's ``geometry_points``), so any
registered mechanism animates.  Written with matplotlib's PillowWriter.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from hmgen.runtime.binding import library
from .figures import geometry_points
from hmgen.runtime.params import load_params


class RunFolderError(ValueError):
    """The folder is not a complete run, or lacks the asked case."""


def load_run(run_dir, case: str | None = None) -> dict:
    run_dir = Path(run_dir)
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text())
        data = np.load(run_dir / "trajectories.npz")
    except FileNotFoundError as exc:
        raise RunFolderError(f"{run_dir}: not a run folder ({Path(exc.filename).name} missing)") from None
    cases = sorted({k.split(".", 1)[0] for k in data.files if k.endswith(".tau")})
    if not cases:
        raise RunFolderError(f"{run_dir}: trajectories.npz holds no case with torques")
    case = case or cases[0]
    if case not in cases:
        raise RunFolderError(f"{run_dir}: no case {case!r}; choose from {', '.join(cases)}")
    return {"mechanism": metrics["mechanism"]["name"], "params": metrics["parameter_files"]["plant"]["path"],
            "mode": int(metrics["plant"]["mode"]), "case": case, "t": data[f"{case}.time"],
            "q": data[f"{case}.q"], "tau": data[f"{case}.tau"]}


def frames_of(run: dict, n_frames: int):
    """Frame indices, evenly spaced over the run."""
    return np.unique(np.linspace(0, len(run["t"]) - 1, n_frames).round().astype(int))


def configurations(run: dict, idx):
    """Points and segments of the mechanism at samples ``idx``, and the output point's track."""
    lib = library(run["mechanism"])
    p = load_params(run["params"], run["mechanism"])
    mech = lib.meta["mechanism"]
    values = dict(zip(lib.param_names, p.tolist()))
    out_name = (lib.meta.get("output") or {}).get("point")
    confs = []
    for i in idx:
        q = run["q"][i]
        dep = lib.dependent_angles(p, run["mode"], q)
        coords = dict(zip(lib.q_names, q)) | dict(zip(lib.qdep_names, dep))
        confs.append(geometry_points(mech, values, coords))
    track = np.array([c[0][out_name] for c in confs]) if out_name else None
    return confs, track, out_name


def animate(run: dict, out: Path, n_frames: int = 60, fps: int = 15) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    idx = frames_of(run, n_frames)
    confs, track, out_name = configurations(run, idx)
    allpts = np.array([pt for pts, _ in confs for pt in pts.values()])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    pad = 0.08 * max(hi - lo)
    fig = plt.figure(figsize=(9, 4.2))
    ax = fig.add_axes([0.05, 0.1, 0.42, 0.82])
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    if track is not None:
        ax.plot(track[:, 0], track[:, 1], "C2-", lw=0.8, label=f"path of {out_name}")
        ax.legend(fontsize=8, loc="lower left")
    lines = [ax.plot([], [], "k-o", ms=3, lw=2)[0] for _ in confs[0][1]]
    dot = ax.plot([], [], "C3o", ms=6)[0]
    title = ax.set_title("")
    t, tau = run["t"], run["tau"]
    cursors = []
    for j in range(tau.shape[1]):
        a = fig.add_axes([0.58, 0.56 - 0.44 * j, 0.4, 0.36])
        a.plot(t, tau[:, j], f"C{j}-", lw=0.9)
        a.set_ylabel(f"tau{j + 1} [N m]")
        a.grid(alpha=0.3)
        if j == tau.shape[1] - 1:
            a.set_xlabel("t [s]")
        cursors.append(a.axvline(t[0], color="k", lw=0.8))

    def draw(k):
        pts, segs = confs[k]
        for line, (a_, b_) in zip(lines, segs):
            line.set_data([a_[0], b_[0]], [a_[1], b_[1]])
        if out_name:
            dot.set_data([pts[out_name][0]], [pts[out_name][1]])
        for c in cursors:
            c.set_xdata([t[idx[k]], t[idx[k]]])
        title.set_text(f"{run['mechanism']}, {run['case']}: t = {t[idx[k]]:.2f} s")
        return [*lines, dot, *cursors, title]

    anim = FuncAnimation(fig, draw, frames=len(confs), blit=False)
    anim.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen sim animate", description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="run folder written by `python -m hmgen.sim run`")
    ap.add_argument("--case", help="case name (default: the first)")
    ap.add_argument("--out", help="GIF path (default RUN/animation_<case>.gif)")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--fps", type=int, default=15)
    args = ap.parse_args(argv)
    if args.frames < 2 or args.fps < 1:
        print("error: --frames must be >= 2 and --fps >= 1", file=sys.stderr)
        return 2
    try:
        run = load_run(args.run, args.case)
    except RunFolderError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(args.run) / f"animation_{run['case']}.gif"
    animate(run, out, args.frames, args.fps)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
