"""The co-design's figures: Pareto front, motor torques against CV angle, linkage to scale, C-loop output."""

from __future__ import annotations

import math

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def points(model, p, mode, q):
    """Every named point (name -> (x, y)) of the mechanism at independent angles q, from the meta's bodies."""
    meta = model.meta
    names = [pp["name"] for pp in sorted(meta["parameters"], key=lambda pp: pp["index"])]
    env = dict(zip(names, [float(v) for v in p]))
    qdep = np.array(model.guard(p, model.sigma(mode), q)[0]).ravel()
    env.update(zip(meta["q_ind"], [float(v) for v in q]))
    env.update(zip(meta["q_dep"], qdep))
    env["pi"] = math.pi

    def val(expr):
        return float(eval(str(expr), {"__builtins__": {}}, env))  # meta expressions: names and numbers only

    pts = {g["name"]: (val(g["x"]), val(g["y"])) for g in meta["mechanism"]["ground"]}
    lines = []
    for b in meta["mechanism"]["bodies"]:
        if b["type"] == "link":
            a = env[b["coordinate"]]
            o = pts[b["proximal"]]
            for pt in b["points"]:
                L = val(pt["along"])
                pts[pt["name"]] = (o[0] + L * math.cos(a), o[1] + L * math.sin(a))
                lines.append((o, pts[pt["name"]]))
        else:
            o = pts[b["origin"]]
            d = val(b["direction"])
            s = env[b["coordinate"]]
            pts[b["points"][0]["name"]] = (o[0] + s * math.cos(d), o[1] + s * math.sin(d))
    return pts, lines


def figures(out, spec, hm, ev_hm, dd, ev_dd, ev_ship, front, cl, p0, dd_peak, dd_energy) -> list[str]:
    plt = _plt()
    files = []
    # Pareto front, as fractions of the optimised direct drive's peak and energy
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ok = [f for f in front if f.get("peak") is not None]
    if ok:
        ax.plot([f["energy"] / dd_energy for f in ok], [f["peak"] / dd_peak for f in ok], "o-", color="C0",
                label="HM servo, optimiser's model (front)")
    cl_ok = [f for f in front if f.get("c_loop_ratio_energy") is not None]
    if cl_ok:
        ax.plot([f["c_loop_ratio_energy"] for f in cl_ok], [f["c_loop_ratio_peak"] for f in cl_ok], "^", color="C2",
                label="the same designs in the C loop")
    ch = [f for f in front if f.get("chosen")]
    if ch and ch[0].get("c_loop_ratio_energy") is not None:
        ax.plot([ch[0]["c_loop_ratio_energy"]], [ch[0]["c_loop_ratio_peak"]], "*", color="C3", ms=12,
                label="chosen design, C loop")
    ax.axvline(0.15, color="k", ls="--", lw=0.8)
    ax.axhline(0.25, color="k", ls="--", lw=0.8, label="targets (25 % peak, 15 % energy)")
    ax.plot([0.12], [0.15], "P", color="0.4", label="Tso & Li 2008 (12 % energy, 15 % torque)")
    ax.set_xlabel("servo energy per cycle / direct drive's")
    ax.set_ylabel("servo peak torque / direct drive's")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "pareto.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    files.append("pareto.png")
    # torques against CV angle
    fig, axs = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    th = ev_hm["theta"]
    s = ev_hm["signals"]
    sv, cv = 1 - spec.cv_joint, spec.cv_joint
    axs[0].plot(th, s[f"u{sv}"], "C0-", label="HM servo (optimiser's model)")
    axs[0].plot(th, s[f"u{cv}"], "C1-", label="HM CV motor (ideal constant speed)")
    if ev_dd is not None:
        axs[0].plot(ev_dd["theta"], ev_dd["signals"][f"u{dd.motor}"], "C3-", label="direct drive, optimised")
    ths = np.mod(cl["theta"], 2 * math.pi)
    o = np.argsort(ths)
    axs[1].plot(ths[o], cl["tau"][o, sv], "C0-", lw=0.8, label="HM servo, C loop (last cycle)")
    axs[1].plot(ths[o], cl["tau"][o, cv], "C1-", lw=0.8, label="HM CV slip motor, C loop")
    for ax in axs:
        ax.set_ylabel("motor torque [N m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axs[1].set_xlabel("cycle angle (CV crank past its phase) [rad]")
    fig.tight_layout()
    fig.savefig(out / "torques.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    files.append("torques.png")
    # linkage to scale: start and optimum at a few cycle angles
    fig, axs = plt.subplots(1, 2, figsize=(9, 4.5), sharey=True)
    for ax, (title, ev, lay) in zip(axs, (("start (shipped, scenario's servo)", ev_ship, hm),
                                           ("optimum", ev_hm, hm))):
        p = np.array(ev["signals"]["p"]).ravel()
        for k, frac in enumerate((0.0, 0.25, 0.5, 0.75)):
            i = int(frac * len(ev["theta"]))
            q = [ev["signals"]["q0"][i], ev["signals"]["q1"][i]]
            try:
                pts, lines = points(lay.model, p, spec.mode, q)
            except Exception:
                continue
            for a, b in lines:
                ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=f"C{k}", lw=1.5, alpha=0.8)
            for name, (x_, y_) in pts.items():
                ax.plot(x_, y_, "o", color=f"C{k}", ms=3)
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
    axs[0].set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(out / "linkage.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    files.append("linkage.png")
    # C loop output
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(ths[o], cl["y"][o] * 1e3, "C0-", lw=0.9, label="C loop, last cycle")
    ax.axhspan((spec.bottom - spec.dwell_band) * 1e3, (spec.bottom + spec.dwell_band) * 1e3, color="C2", alpha=0.3,
               label="bottom / dwell band")
    ax.axhspan((spec.top - spec.top_tol) * 1e3, (spec.top + spec.top_tol) * 1e3, color="C1", alpha=0.3, label="top")
    ax.axvspan(*spec.dwell, color="0.8", alpha=0.4)
    ax.set_xlabel("cycle angle [rad]")
    ax.set_ylabel("output [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "closed_loop.png", dpi=110, metadata={"Software": None})
    plt.close(fig)
    files.append("closed_loop.png")
    return files
