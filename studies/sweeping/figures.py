"""Figures and a summary of a sweep's table: distributions per case against the uncertainty level.

``fig_sweep_error.png`` (RMS and peak error) and ``fig_sweep_torque.png``
(RMS and peak torque, chattering): one panel per joint and statistic, one
box per (case, level) over the draws - the box spans the 25-75 %
quantiles, the whiskers 5-95 %, the line is the median; the error on a log
scale, since the controllers differ by orders of magnitude.  A grid point
(dt, gains, ...) that varies within a case gets its own boxes and label.  Runs that did
not complete are left out of the boxes and counted in ``summary.md``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

DPI = 120
QUANTILES = (5, 25, 50, 75, 95)


def read_table(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


#: Input columns that tell runs of one case apart besides the draw.
_NOT_VARIANT = ("run", "case", "label", "level", "draw", "distribution")


def variant_labels(rows: list[dict]) -> list[str]:
    """Each row's label plus the inputs (dt, gains, ...) that vary within its case, so grid points stay apart."""
    inputs = [c for c in rows[0] if c not in _NOT_VARIANT and not c.startswith("model_")] if rows else []
    inputs = inputs[: inputs.index("status")] if "status" in inputs else inputs
    by_case: dict[str, list[dict]] = {}
    for r in rows:
        by_case.setdefault(r["case"], []).append(r)
    varying = {c: [k for k in inputs if len({r[k] for r in rs}) > 1] for c, rs in by_case.items()}
    out = []
    for r in rows:
        extra = ", ".join(f"{k} = {r[k]}" for k in varying[r["case"]])
        out.append(f"{r['label']} ({extra})" if extra else r["label"])
    return out


def groups(rows: list[dict], metric: str):
    """{case label: {level: values of ``metric`` over its ok runs}} in table order."""
    out: dict[str, dict[float, list[float]]] = {}
    for r, lab in zip(rows, variant_labels(rows)):
        if r["level"] == "":
            continue
        d = out.setdefault(lab, {})
        vals = d.setdefault(float(r["level"]), [])
        if r["status"] == "ok" and r[metric] != "":
            vals.append(float(r[metric]))
    return out


def _boxes(ax, data: dict, scale: float, log: bool):
    labels = list(data)
    levels = sorted({lv for d in data.values() for lv in d})
    width = 0.8 / max(1, len(labels))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, lab in enumerate(labels):
        pos, stats = [], []
        for j, lv in enumerate(levels):
            v = np.asarray(data[lab].get(lv, []), dtype=float) * scale
            if len(v) == 0:
                continue
            q5, q25, q50, q75, q95 = np.percentile(v, QUANTILES)
            stats.append({"med": q50, "q1": q25, "q3": q75, "whislo": q5, "whishi": q95, "fliers": []})
            pos.append(j + (i - (len(labels) - 1) / 2) * width)
        if stats:
            c = colours[i % len(colours)]
            ax.bxp(stats, positions=pos, widths=width * 0.85, patch_artist=True, manage_ticks=False,
                   boxprops={"facecolor": c, "alpha": 0.5, "edgecolor": c}, medianprops={"color": "k"},
                   whiskerprops={"color": c}, capprops={"color": c})
            ax.plot([], [], color=c, lw=6, alpha=0.5, label=lab)
    ax.set_xticks(range(len(levels)), [f"{100 * lv:g} %" for lv in levels])
    ax.set_xlabel("parameter uncertainty (relative, per parameter)")
    if log:
        ax.set_yscale("log")
        lo, hi = ax.get_ylim()
        if hi > 100 * lo:
            # Minor tick labels over decades are dozens of texts to lay out, and say nothing.
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.grid(True, alpha=0.3)


def distribution_figure(path: Path, rows: list[dict], panels, nq: int, title: str):
    """One row of panels (one per joint) per ``(stat, ylabel, scale, log)`` in ``panels``."""
    fig, axes = plt.subplots(len(panels), nq, figsize=(6.2 * nq, 4.2 * len(panels)), squeeze=False)
    for i, (stat, ylabel, scale, log) in enumerate(panels):
        for j in range(nq):
            ax = axes[i][j]
            _boxes(ax, groups(rows, f"{stat}_{j + 1}"), scale, log)
            ax.set_ylabel(ylabel.format(j=j + 1))
            ax.set_title(f"joint {j + 1}")
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    # Fixed margins instead of tight_layout, which measures every text twice over.
    fig.subplots_adjust(left=0.08, right=0.985, top=1 - 0.75 / (4.2 * len(panels)), bottom=0.6 / (4.2 * len(panels)),
                        hspace=0.42, wspace=0.22)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def summary(rows: list[dict], nq: int) -> str:
    """A markdown table: per case and level, runs, failures and the quantiles of RMS error and torque."""
    lines = ["| case | level | runs | not ok | " + " | ".join(
        f"RMS e{j} median [5 %, 95 %] (mrad)" for j in range(1, nq + 1)) + " | " + " | ".join(
        f"RMS tau{j} median [5 %, 95 %] (N m)" for j in range(1, nq + 1)) + " |",
        "|" + "---|" * (4 + 2 * nq)]
    order: dict[tuple[str, float], list[dict]] = {}
    for r, lab in zip(rows, variant_labels(rows)):
        if r["level"] != "":
            order.setdefault((lab, float(r["level"])), []).append(r)
    for (lab, lv), rs in order.items():
        ok = [r for r in rs if r["status"] == "ok"]
        cells = []
        for stat, scale, fmt in (("rms_error", 1e3, "{:.3g}"), ("rms_torque", 1.0, "{:.3g}")):
            for j in range(1, nq + 1):
                v = np.array([float(r[f"{stat}_{j}"]) for r in ok]) * scale
                if len(v) == 0:
                    cells.append("-")
                    continue
                q5, q50, q95 = np.percentile(v, (5, 50, 95))
                cells.append(f"{fmt.format(q50)} [{fmt.format(q5)}, {fmt.format(q95)}]")
        lines.append(f"| {lab} | {100 * lv:g} % | {len(rs)} | {len(rs) - len(ok)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_all(out: Path, table: Path, sweep) -> list[Path]:
    """The figures and summary.md of a sweep with ``[uncertainty]`` (nothing without it)."""
    rows = read_table(table)
    if not any(r["level"] != "" for r in rows):
        return []
    nq = sweep.nq
    f1, f2 = out / "fig_sweep_error.png", out / "fig_sweep_torque.png"
    distribution_figure(f1, rows, [("rms_error", "RMS tracking error e{j} (mrad)", 1e3, True),
                                   ("max_error", "max |e{j}| (mrad)", 1e3, True)], nq,
                        "Tracking error against the estimate's uncertainty")
    # RMS torque is mostly the feedforward that every controller shares: a linear
    # axis; the chattering (mean torque step) is where the laws differ.
    distribution_figure(f2, rows, [("rms_torque", "RMS torque tau{j} (N m)", 1.0, False),
                                   ("max_torque", "max |tau{j}| (N m)", 1.0, False),
                                   ("chattering", "chattering of tau{j} (N m per step)", 1.0, False)], nq,
                        "Torque against the estimate's uncertainty")
    s = out / "summary.md"
    s.write_text(summary(rows, nq), encoding="utf-8")
    return [f1, f2, s]
