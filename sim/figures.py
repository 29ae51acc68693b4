"""Figures of a run (matplotlib, Agg backend), written atomically."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .cloop import Run  # noqa: E402
from .output import atomic_path  # noqa: E402

DPI = 120


def _save(fig, path: Path) -> None:
    # A fixed metadata dict keeps matplotlib's version/date out of the PNG.
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def _dec(run: Run, every: int):
    return slice(None, None, max(1, every))


def desired_joints(path: Path, t: np.ndarray, q_des: np.ndarray, q34_des: np.ndarray) -> None:
    """Fig. 3 analogue: q_d1, q_d2 (independent) and q_d3, q_d4 (dependent, unwrapped)."""
    fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    series = [q_des[:, 0], q_des[:, 1], np.unwrap(q34_des[:, 0]), np.unwrap(q34_des[:, 1])]
    for i, (ax, y) in enumerate(zip(axs, series)):
        ax.plot(t, y, lw=1.2)
        ax.set_ylabel(f"$q_{{d{i + 1}}}$ [rad]")
        ax.grid(True, alpha=0.3)
    axs[-1].set_xlabel("time [s]")
    axs[0].set_title("Desired joints (q$_{d3}$, q$_{d4}$ from the loop closure, plant parameters)")
    fig.tight_layout()
    _save(fig, path)


def tracking_errors(path: Path, runs: list[tuple[str, Run]], title: str, every: int) -> None:
    fig, axs = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for label, r in runs:
        s = _dec(r, every)
        for j in range(2):
            axs[j].plot(r.t[s], r.error[s, j] * 1e3, lw=1.0, label=label)
    for j in range(2):
        axs[j].set_ylabel(f"$e_{j + 1} = q_{j + 1} - q_{{d{j + 1}}}$ [mrad]")
        axs[j].grid(True, alpha=0.3)
    axs[0].legend(fontsize=8, loc="upper right")
    axs[-1].set_xlabel("time [s]")
    axs[0].set_title(title)
    fig.tight_layout()
    _save(fig, path)


def torques(path: Path, runs: list[tuple[str, Run]], every: int, zoom: tuple[float, float]) -> None:
    """Full horizon (decimated) on the left, a short window at every sample on the right."""
    fig, axs = plt.subplots(2, 2, figsize=(11, 6), sharey="row", gridspec_kw={"width_ratios": [2, 1]})
    for n, (label, r) in enumerate(runs):
        s = _dec(r, every)
        z = (r.t >= zoom[0]) & (r.t <= zoom[1])
        # The first run (the switching law) is drawn faint so the smooth ones stay visible on top.
        style = {"lw": 0.6, "alpha": 0.45} if n == 0 else {"lw": 1.6 - 0.5 * (n - 1)}
        for j in range(2):
            axs[j, 0].plot(r.t[s], r.tau[s, j], label=label, zorder=n, **style)
            axs[j, 1].step(r.t[z], r.tau[z, j], where="post", zorder=n, **style)
    for j in range(2):
        axs[j, 0].set_ylabel(f"$\\tau_{j + 1}$ [N m]")
        for ax in axs[j]:
            ax.grid(True, alpha=0.3)
    axs[1, 0].set_xlabel(f"time [s] (every {every}th sample)")
    axs[1, 1].set_xlabel("time [s] (every sample, ZOH)")
    axs[0, 0].set_title("Joint torques")
    axs[0, 1].set_title(f"zoom {zoom[0]:g}-{zoom[1]:g} s")
    leg = axs[0, 0].legend(fontsize=8, loc="upper right", framealpha=0.9)
    for h in leg.get_lines():
        h.set_alpha(1.0)
    fig.tight_layout()
    _save(fig, path)


def mechanism(path: Path, p: np.ndarray, run: Run, instants) -> None:
    """The linkage (plant geometry) drawn at a few instants of ``run``."""
    L1, L2, L3, _L4, L5 = p[:5]
    fig, ax = plt.subplots(figsize=(8, 6))
    cmap = plt.get_cmap("viridis")
    for n, ti in enumerate(instants):
        k = int(np.argmin(np.abs(run.t - ti)))
        q1, q2 = run.q[k]
        q3, _q4 = run.q34[k]
        P1 = np.array([L1 * np.cos(q1), L1 * np.sin(q1)])
        P2 = np.array([L5 + L2 * np.cos(q2), L2 * np.sin(q2)])
        P3 = P1 + L3 * np.array([np.cos(q3), np.sin(q3)])
        pts = np.array([[0.0, 0.0], P1, P3, P2, [L5, 0.0]])
        c = cmap(n / max(1, len(instants) - 1))
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=c, lw=2, ms=4, label=f"t = {run.t[k]:.2f} s")
        ax.plot(*P3, "s", color=c, ms=6)
    ax.plot([0, L5], [0, 0], "k-", lw=4, alpha=0.5)
    ax.plot([0, L5], [0, 0], "k^", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("Five-bar linkage at a few instants (squares: P3)")
    fig.tight_layout()
    _save(fig, path)
