"""Figures of a run (matplotlib, Agg backend), for any scenario.

Every figure is built from the scenario's cases, not from their names:
cases are grouped by controller (one tracking-error figure each) and,
within a figure, ordered by model; each case gets its own panel row, and
the rows of a column share one scale so that cases compare at a glance; a
case far smaller than the column's largest (below 1/ZOOM_BELOW of it) also
gets an inset zoom panel on its own scale, so it is not a flat line.
Legends sit outside the panels, in space reserved for them.  Errors are in
mrad for an angle and mm for a displacement (the meta's coordinate kinds).
Wherever a signal has more samples than a panel has
pixels it is drawn as the min/max envelope of each bin (a torque switching
sign every sample would otherwise alias into quiet stretches), and the
x label says how many samples a bin holds.  A case that stopped early gets
a red dashed line and a note at the time it stopped.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .output import atomic_path  # noqa: E402

from hmgen.runtime.geometry import evaluate

DPI = 120
#: Bins per trace: about the width of a panel in pixels at DPI.
MAX_POINTS = 1500
ERROR_FIGURES = {"computed_torque": "fig4_computed_torque.png", "sliding_mode": "fig5_sliding_mode.png",
                 "adaptive": "fig6_adaptive.png"}
TITLES = {"computed_torque": "Computed torque", "sliding_mode": "Computed torque + sliding mode",
          "adaptive": "Adaptive (Slotine-Li)"}
#: The adaptive cases' estimates against the plant's base parameters.
THETA_FIGURE = "fig7_theta_hat.png"
#: A row whose peak is below 1/ZOOM_BELOW of its column's gets a zoom inset.
ZOOM_BELOW = 20.0
#: Display unit of an error in a coordinate of each kind (meta "coordinates"): (factor from SI, unit).
ERROR_UNITS = {"angle": (1e3, "mrad"), "displacement": (1e3, "mm")}


def error_units(kinds) -> list[tuple[float, str]]:
    """(factor, unit) per coordinate kind; an unknown kind stays in SI with no unit name."""
    return [ERROR_UNITS.get(k, (1.0, "SI")) for k in kinds]


def _save(fig, path: Path, tight: bool = False) -> None:
    # A fixed metadata dict keeps matplotlib's version/date out of the PNG.
    # ``tight`` costs a second draw; the panel grids get fixed margins instead
    # (:func:`_margins`), which with dozens of axes is most of the time saved.
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": None},
                    **({"bbox_inches": "tight"} if tight else {}))
    plt.close(fig)


def _margins(fig, left: float = 1.45, right: float = 0.4, top: float = 0.8, bottom: float = 0.55,
             hspace: float = 0.35, wspace: float = 0.28) -> None:
    """Fixed margins in inches (no layout pass: it redraws every axis)."""
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h, hspace=hspace,
                        wspace=wspace)


# ------------------------------------------------------------------ helpers
def grouped(pairs):
    """``(case, run)`` pairs ordered by model (first appearance), then by scenario order."""
    order = {}
    for c, _ in pairs:
        order.setdefault(c.model, len(order))
    return sorted(pairs, key=lambda cr: order[cr[0].model])


def envelope(t: np.ndarray, y: np.ndarray, bins: int = MAX_POINTS):
    """``(t_bin, lo, hi, k)``: min and max of ``y`` over consecutive bins of ``k`` samples.

    ``k = 1`` (no more samples than bins) returns the samples themselves as
    both ``lo`` and ``hi``; ``t_bin`` is each bin's first sample time.
    """
    n = len(t)
    if n == 0:
        return t, y, y, 1
    k = max(1, math.ceil(n / bins))
    if k == 1:
        return t, y, y, 1
    idx = np.arange(0, n, k)
    return t[idx], np.minimum.reduceat(y, idx), np.maximum.reduceat(y, idx), k


def _trace(ax, t, y, color, label=None):
    tb, lo, hi, k = envelope(t, y)
    if k == 1:
        ax.plot(tb, lo, color=color, lw=1.0, label=label)
    else:
        # The edge keeps a bin whose min equals its max visible.
        ax.fill_between(tb, lo, hi, facecolor=color, edgecolor=color, alpha=0.6, lw=0.6, label=label, step="post")
    return k


def _mark_stop(ax, run, note: bool) -> None:
    if run.complete:
        return
    ts = float(run.t[-1]) if len(run.t) else 0.0
    ax.axvline(ts, color="red", ls="--", lw=1.2)
    if note:
        ax.text(ts, 0.95, f" stopped at t = {ts:.4g} s", transform=ax.get_xaxis_transform(), color="red",
                fontsize=7, va="top", ha="left" if ts < 0.5 * max(ax.get_xlim()[1], 1e-9) else "right")


def _bins_note(k: int) -> str:
    return "every sample" if k == 1 else f"min/max over bins of {k} samples"


def _row_label(case) -> str:
    return "\n".join(textwrap.wrap(case.label, 26)) + f"\n({case.model}, {case.control})"


def _colors(n: int):
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def _shared_scale(col_axes, series, colors, t_series, step: bool = False) -> None:
    """One y range for a column of panels; a row far below it gets an inset on its own scale."""
    peaks = [float(np.nanmax(np.abs(y))) if len(y) and np.isfinite(y).any() else 0.0 for y in series]
    top = max(peaks, default=0.0)
    if not top > 0 or not math.isfinite(top):
        return
    for ax in col_axes:
        ax.set_ylim(-1.08 * top, 1.08 * top)
    for ax, y, t, peak, color in zip(col_axes, series, t_series, peaks, colors):
        if 0 < peak < top / ZOOM_BELOW:
            ins = ax.inset_axes([0.64, 0.56, 0.34, 0.4])
            if step:
                ins.step(t, y, where="post", color=color, lw=0.8)
            else:
                _trace(ins, t, y, color)
            ins.set_xlim(ax.get_xlim())
            ins.tick_params(labelsize=5, length=2, pad=1)
            ins.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
            ins.yaxis.get_offset_text().set_fontsize(5)
            ins.set_xticklabels([])
            ins.set_title(f"zoom x{top / peak:.3g}", fontsize=5, pad=1)
            ins.grid(True, alpha=0.3)


def _suptitle(fig, text: str, fontsize: float = 10) -> float:
    """The figure title wrapped to the figure's width; returns the inches it needs beyond one line."""
    chars = max(20, int(fig.get_size_inches()[0] * 72 / (0.55 * fontsize)) - 4)
    lines = textwrap.wrap(text, chars)
    fig.suptitle("\n".join(lines), fontsize=fontsize)
    return (len(lines) - 1) * fontsize / 72 * 1.3


def _legend_below(fig, handles, labels, ncol: int, fontsize: float = 7) -> float:
    """A figure legend under the panels; returns the inches it needs (add it to the bottom margin)."""
    rows = math.ceil(len(labels) / ncol)
    lines = max((lab.count("\n") + 1 for lab in labels), default=1)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=fontsize, frameon=False,
               bbox_to_anchor=(0.5, 0.0))
    return 0.1 + rows * lines * fontsize / 72 * 1.45


# ------------------------------------------------------------------ figures
def desired_joints(path: Path, desired, scenario) -> None:
    """Fig. 3 analogue: the independent and (loop-closure) dependent desired coordinates."""
    names = list(scenario.q_names) + list(scenario.q_dep_names)
    series = [desired.q[:, j] for j in range(scenario.nq)]
    series += [np.unwrap(desired.q_dep[:, j]) for j in range(desired.q_dep.shape[1])]
    fig, axs = plt.subplots(len(series), 1, figsize=(7, 1.9 * len(series) + 1.0), sharex=True, squeeze=False)
    axs = axs[:, 0]
    for ax, y, name in zip(axs, series, names):
        ax.plot(desired.t, y, lw=1.2)
        ax.set_ylabel(f"{name}$_d$ [rad]")
        ax.grid(True, alpha=0.3)
    if desired.stops_at is not None:
        for ax in axs:
            ax.axvline(desired.stops_at, color="red", ls="--", lw=1.2)
        axs[0].text(desired.stops_at, 0.95, f" leaves the workspace at t = {desired.stops_at:.4g} s",
                    transform=axs[0].get_xaxis_transform(), color="red", fontsize=7, va="top")
    axs[-1].set_xlabel("time [s]")
    dep = ", ".join(scenario.q_dep_names)
    axs[0].set_title(f"Desired coordinates ({dep} from the loop closure, plant parameters)" if dep
                     else "Desired coordinates")
    _margins(fig, left=0.9)
    _save(fig, path)


def tracking_errors(path: Path, pairs, controller: str, kinds=None) -> None:
    """One row per case, one column per independent coordinate: ``e = q - q_des``
    [mrad for an angle, mm for a displacement; ``kinds`` from the meta, default angles]."""
    nq = pairs[0][1].q.shape[1]
    units = error_units(kinds or ["angle"] * nq)
    fig, axs = plt.subplots(len(pairs), nq, figsize=(5.2 * nq, 1.9 * len(pairs) + 1.2), sharex=True,
                            squeeze=False)
    colors = _colors(len(pairs))
    k = 1
    for row, ((case, r), color) in enumerate(zip(pairs, colors)):
        for j in range(nq):
            ax = axs[row, j]
            k = max(k, _trace(ax, r.t, r.error[:, j] * units[j][0], color))
            ax.grid(True, alpha=0.3)
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
            _mark_stop(ax, r, note=(j == 0))
            if row == 0:
                ax.set_title(f"$e_{{{j + 1}}}$ [{units[j][1]}]", fontsize=9)
        axs[row, 0].set_ylabel(_row_label(case), fontsize=7)
    for j in range(nq):
        _shared_scale(axs[:, j], [r.error[:, j] * units[j][0] for _, r in pairs], colors, [r.t for _, r in pairs])
        axs[-1, j].set_xlabel(f"time [s] ({_bins_note(k)})")
    extra = _suptitle(fig, f"{TITLES.get(controller, controller)}: tracking errors, one scale per coordinate "
                           f"(insets: cases below 1/{ZOOM_BELOW:g} of it, zoomed)")
    _margins(fig, top=0.8 + extra)
    _save(fig, path)


def torques(path: Path, pairs, zoom: tuple[float, float] | None = None) -> None:
    """Per case: each torque over the whole horizon (envelope) and a short window at every sample."""
    nq = pairs[0][1].tau.shape[1]
    horizon = max((float(r.t[-1]) for _, r in pairs if len(r.t)), default=0.0)
    if zoom is None:
        z0 = min(1.0, 0.5 * horizon)
        zoom = (z0, z0 + min(0.005, 0.1 * horizon))
    fig, axs = plt.subplots(len(pairs), 2 * nq, figsize=(3.6 * 2 * nq, 1.8 * len(pairs) + 1.2), squeeze=False,
                            sharex="col", gridspec_kw={"width_ratios": [2] * nq + [1] * nq})
    colors = _colors(len(pairs))
    k = 1
    for row, ((case, r), color) in enumerate(zip(pairs, colors)):
        z = (r.t >= zoom[0]) & (r.t <= zoom[1])
        for j in range(nq):
            ax, axz = axs[row, j], axs[row, nq + j]
            k = max(k, _trace(ax, r.t, r.tau[:, j], color))
            _mark_stop(ax, r, note=(j == 0))
            if z.any():
                axz.step(r.t[z], r.tau[z, j], where="post", color=color, lw=0.9)
            else:
                axz.text(0.5, 0.5, "no samples\nin this window", transform=axz.transAxes, ha="center",
                         va="center", fontsize=7, color="red")
            axz.set_xlim(*zoom)
            for a in (ax, axz):
                a.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title(f"$\\tau_{{{j + 1}}}$ [N m], whole horizon", fontsize=9)
                axz.set_title(f"$\\tau_{{{j + 1}}}$, {zoom[0]:g}-{zoom[1]:g} s", fontsize=9)
        axs[row, 0].set_ylabel(_row_label(case), fontsize=7)
    for j in range(nq):
        _shared_scale(axs[:, j], [r.tau[:, j] for _, r in pairs], colors, [r.t for _, r in pairs])
        zs = [(r.t >= zoom[0]) & (r.t <= zoom[1]) for _, r in pairs]
        _shared_scale(axs[:, nq + j], [r.tau[z, j] for (_, r), z in zip(pairs, zs)], colors,
                      [r.t[z] for (_, r), z in zip(pairs, zs)], step=True)
        axs[-1, j].set_xlabel(f"time [s] ({_bins_note(k)})")
        axs[-1, nq + j].set_xlabel("time [s] (every sample, ZOH)")
    extra = _suptitle(fig, f"Joint torques, one scale per column (insets: cases below 1/{ZOOM_BELOW:g} of it, "
                           "zoomed)")
    _margins(fig, wspace=0.4, top=0.8 + extra)
    _save(fig, path)


def theta_hat(path: Path, pairs, theta_true, names) -> None:
    """One panel per base parameter: each adaptive case's estimate over time and the plant's value (dashed).

    The last panel is every case's relative error norm ``|theta_hat - theta| / |theta|`` on a log scale.
    """
    theta_true = np.asarray(theta_true, float)
    n = len(names)
    cols = 2
    rows = (n + 1 + cols - 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(10.5, 1.9 * rows + 1.2), sharex=True, squeeze=False)
    flat = axs.ravel()
    colors = _colors(len(pairs))
    k = 1
    for i, name in enumerate(names):
        ax = flat[i]
        for (case, r), color in zip(pairs, colors):
            k = max(k, _trace(ax, r.t, r.theta_hat[:, i], color, label=case.label if i == 0 else None))
            _mark_stop(ax, r, note=False)
        ax.axhline(theta_true[i], color="k", ls="--", lw=0.9, label="plant" if i == 0 else None)
        ax.set_title(name, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    ax = flat[n]
    scale = np.linalg.norm(theta_true)
    for (case, r), color in zip(pairs, colors):
        rel = np.linalg.norm(r.theta_hat - theta_true, axis=1) / scale
        # A frozen estimate (Gamma = 0) is a flat line; a zero would break the log axis.
        ax.semilogy(r.t, np.maximum(rel, 1e-300), color=color, lw=1.0)
    ax.set_title("|theta_hat - theta| / |theta|", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    for a in flat[n + 1:]:
        a.set_visible(False)
    for a in axs[-1]:
        a.set_xlabel(f"time [s] ({_bins_note(k)})")
    # The legend below the panels, not over the first one (J1's).
    handles, labels = flat[0].get_legend_handles_labels()
    below = _legend_below(fig, handles, labels, ncol=2)
    fig.set_size_inches(fig.get_size_inches()[0], fig.get_size_inches()[1] + below)
    fig.suptitle("Adaptive law: estimated base parameters (units of each) against the plant's (dashed)",
                 fontsize=10)
    _margins(fig, left=0.9, wspace=0.3, hspace=0.5, bottom=0.55 + below)
    _save(fig, path)


# ------------------------------------------------------------------ mechanism
# The meta's expression evaluator is the runtime's (one copy outside the
# gate, whose independent one in verify/expressions.py stays on purpose).
evaluate_expression = evaluate


def geometry_points(mech: dict, values: dict, coords: dict):
    """Positions of every named point and the segments to draw, for one configuration.

    Parameters
    ----------
    mech : dict
        The meta's ``mechanism`` record (docs/contract.md).
    values : dict
        Parameter name -> value.
    coords : dict
        Coordinate name -> value [rad or m].

    Returns
    -------
    (dict, list)
        Point name -> ``np.array([x, y])`` [m]; segments as pairs of points.
    """
    e = lambda s: evaluate_expression(s, values)  # noqa: E731
    pts = {g["name"]: np.array([e(g["x"]), e(g["y"])]) for g in mech["ground"]}

    def point(name):
        if name in pts:
            return pts[name]
        short = name.rsplit(".", 1)[-1]
        if short in pts:
            return pts[short]
        raise KeyError(f"mechanism geometry: point {name!r} is used before it is defined")

    segments = []
    for body in mech["bodies"]:
        q = float(coords[body["coordinate"]])
        if body["type"] == "link":
            o = point(body["proximal"])
            u, n = np.array([math.cos(q), math.sin(q)]), np.array([-math.sin(q), math.cos(q)])
            for p in body["points"]:
                pts[p["name"]] = o + e(p["along"]) * u + e(p.get("across", "0")) * n
                segments.append((o, pts[p["name"]]))
        elif body["type"] == "slider":
            o = point(body["origin"])
            d = e(body["direction"])
            block = o + q * np.array([math.cos(d), math.sin(d)])
            for p in body["points"]:
                pts[p["name"]] = block
            segments.append((o, block))
        else:
            raise ValueError(f"mechanism geometry: unknown body type {body['type']!r}")
    return pts, segments


def drawer(scenario, meta: dict | None):
    """``(configuration -> (points, segments), ground names, output point names)``, or None.

    The output points are the meta's output point, or else the loop-closing
    points (``loops[].a``), whose path the figure draws.  None when the meta
    has no geometry (generated by a codegen older than the contract).
    """
    names = [p["name"] for p in (meta or {}).get("parameters", [])]
    values = dict(zip(names, scenario.p_plant.tolist()))
    mech = (meta or {}).get("mechanism")
    if not mech or len(names) != len(scenario.p_plant):
        return None
    out = (meta or {}).get("output")
    outputs = [out["point"]] if out else [lp["a"] for lp in mech.get("loops", [])]
    ground = [g["name"] for g in mech["ground"]]
    return (lambda coords: geometry_points(mech, values, coords)), ground, outputs


def mechanism(path: Path, scenario, run, instants, meta: dict | None = None) -> bool:
    """The plant drawn at a few instants of ``run``, with the path of its output point(s).

    Returns False (and writes nothing) when the meta has no geometry.
    """
    draw = drawer(scenario, meta)
    if draw is None or len(run.t) == 0:
        return False
    at, ground, outputs = draw
    qn, dn = scenario.q_names, scenario.q_dep_names
    label = next((c.label for c in scenario.cases if c.name == run.case), run.case)

    dep = run.qdep
    # The loop may record the dependent coordinates only every few samples.
    rows = np.flatnonzero(np.all(np.isfinite(dep), axis=1))
    if len(rows) == 0:
        return False

    def coords(k):
        c = {n: float(run.q[k, j]) for j, n in enumerate(qn)}
        c.update({n: float(dep[k, j]) for j, n in enumerate(dn)})
        return c

    fig, ax = plt.subplots(figsize=(8, 6))
    path_pts = {o: [] for o in outputs}
    for k in rows[::max(1, len(rows) // 4000)]:
        pts, _ = at(coords(k))
        for o in outputs:
            path_pts[o].append(pts[o])
    for o, xy in path_pts.items():
        xy = np.array(xy)
        ax.plot(xy[:, 0], xy[:, 1], "-", color="0.55", lw=0.8,
                label=f"path of {o}, t = 0-{run.t[-1]:.3g} s ({label})")
    cmap = plt.get_cmap("viridis")
    for n, ti in enumerate(instants):
        k = int(rows[np.argmin(np.abs(run.t[rows] - ti))])
        pts, segs = at(coords(k))
        c = cmap(n / max(1, len(instants) - 1))
        for a, b in segs:
            ax.plot([a[0], b[0]], [a[1], b[1]], "-", color=c, lw=2)
        xy = np.array([p for name, p in pts.items() if name not in ground])
        ax.plot(xy[:, 0], xy[:, 1], "o", color=c, ms=4, label=f"t = {run.t[k]:.2f} s")
        for o in outputs:
            ax.plot(*pts[o], "s", color=c, ms=6)
    g = np.array([at(coords(rows[0]))[0][name] for name in ground])
    ax.plot(g[:, 0], g[:, 1], "k^", ms=10)
    if len(g) > 1:
        ax.plot(g[:, 0], g[:, 1], "k-", lw=4, alpha=0.5)
    if not run.complete:
        ax.text(0.01, 0.01, f"{label} stopped at t = {run.t[-1]:.4g} s", transform=ax.transAxes, color="red",
                fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(f"{scenario.mechanism} at a few instants (squares: {', '.join(outputs) or 'none'})")
    _save(fig, path, tight=True)
    return True


# ------------------------------------------------------------------ output point
def output_motion(path: Path, point: str, traces, desired=None, load_window=None) -> None:
    """The output point's position and velocity components over time, all cases on one scale.

    ``traces``: [(case, t, x (n, 2), v (n, 2))]; ``desired``: (t, x) along
    the desired joint path, dashed; ``load_window``: [(t0, t1)] shaded where
    the process load acts.  A component that stays constant (within 1 um in
    every trace, e.g. a ram's x) gets no column: the title gives its value.
    The legend is below the panels, one entry per case."""
    every = [x for _, _, x, _ in traces] + ([desired[1]] if desired is not None else [])
    comps, constant = [], []
    for j, c in enumerate("xy"):
        vals = np.concatenate([x[:, j] for x in every if len(x)]) if every else np.zeros(0)
        if len(vals) and np.isfinite(vals).all() and np.ptp(vals) < 1e-6:
            constant.append(f"{c} = {float(np.mean(vals)) * 1e3:.4g} mm throughout")
        else:
            comps.append((j, c))
    if not comps:
        comps = [(1, "y")]
    ncol = len(comps)
    labels = ["\n".join(textwrap.wrap(f"{case.label} ({case.model}, {case.control})", 44)) for case, *_ in traces]
    legend_cols = 3 if ncol == 2 else 2
    width = 10.5 if ncol == 2 else 7.5
    fig, axs = plt.subplots(2, ncol, figsize=(width, 5.6), squeeze=False, sharex=True)
    colors = _colors(len(traces))
    if desired is not None:
        labels.append("desired joint path")
    for (case, t, x, v), color, label in zip(traces, colors, labels):
        for col, (j, _) in enumerate(comps):
            # labelled in the first column only: the figure legend below takes them from there
            axs[0, col].plot(t, x[:, j] * 1e3, color=color, lw=0.9, label=label if col == 0 else None)
            axs[1, col].plot(t, v[:, j], color=color, lw=0.9)
    if desired is not None:
        td, xd = desired
        for col, (j, _) in enumerate(comps):
            axs[0, col].plot(td, xd[:, j] * 1e3, "k--", lw=0.8, label=labels[-1] if col == 0 else None)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    for ax in axs.ravel():
        for t0, t1 in load_window or ():
            ax.axvspan(t0, t1, color="orange", alpha=0.15, lw=0)
        ax.grid(True, alpha=0.3)
    for col, (j, c) in enumerate(comps):
        axs[0, col].set_ylabel(f"{point} {c} [mm]")
        axs[1, col].set_ylabel(f"{point} v{c} [m/s]")
        axs[1, col].set_xlabel("time [s]")
    below = _legend_below(fig, handles, labels, ncol=legend_cols)
    fig.set_size_inches(width, 5.6 + below)
    title = f"Output point {point}: position and velocity"
    if constant:
        title += f" ({'; '.join(constant)})"
    if load_window:
        title += " (shaded: process load acting)"
    extra = _suptitle(fig, title)
    _margins(fig, wspace=0.3, left=0.9, bottom=0.55 + below, top=0.8 + extra)
    _save(fig, path)
