"""Command line: ``python -m hmgen.studies.sweep SWEEP.toml --out DIR [--workers N | --dask ADDRESS]``.

Runs every run of a sweep file (:mod:`studies.sweeping.spec`) on the verified C
loop, on local processes (default: every core) or on a Dask scheduler, into
one table in DIR (:mod:`studies.sweeping.table`), then the figures and a report
(:mod:`studies.sweeping.figures`).  Running it again on the same DIR resumes: the
runs already in the table are not made again.

Exit status: 0 every run made and ok; 3 every run made but some faulted or
failed (see the table's ``status``); 2 refused (invalid sweep or scenario, unverified
library, an --out holding another sweep or other files without --force, dask missing
or its scheduler without workers, a sweep too large to run), one line on stderr;
130 interrupted (the table made so far is kept for a resume).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from hmgen.runtime.packaged import arg_type
from hmgen.runtime.errors import HmgenError
from hmgen.studies.sweeping.execute import Progress, execute, job_for, result_columns
from hmgen.studies.sweeping.spec import load_sweep, run_inputs
from hmgen.studies.sweeping.table import Table, cell


def columns(sweep) -> list[str]:
    return list(run_inputs(sweep.runs[0], sweep)) + result_columns(sweep.nq)


def run_sweep(sweep_path, out, workers: int | None = None, dask=None, paths=None, figures: bool = True,
              stream=None, force: bool = False) -> dict:
    """Make every run not yet in ``out``'s table; return the timing summary
    (``failed``: the runs whose status is not ok).

    ``force``: write into an --out that holds files that are not a sweep's.

    ``paths``: a :class:`sim.run.Paths` (default: the mechanism's build);
    ``dask``: a scheduler address or a ``distributed.Client``.
    """
    from hmgen.sim.run import open_loop

    stream = stream or sys.stderr
    sweep, scenario = load_sweep(sweep_path)
    open_loop(paths, mechanism=scenario.mechanism)  # refuse an unverified library before any run
    out = Path(out)
    cols = columns(sweep)
    table = Table(out, cols, sweep.identity(), str(sweep.source), force=force)
    rows = {k: r for k, r in table.done_rows().items() if k < len(sweep.runs)}
    todo = [r for r in sweep.runs if r.index not in rows]
    if rows:
        stream.write(f"sweep: resuming, {len(rows)} of {len(sweep.runs)} runs already in {out}\n")
    prog = Progress(len(sweep.runs), len(rows), stream)
    walls: list[float] = []
    cpus: list[float] = []

    def take(new):
        table.append(new)
        for r in new:
            walls.append(r.get("_wall") or 0.0)
            cpus.append(r.get("_cpu") or 0.0)
            rows[int(r["run"])] = {c: cell(r.get(c)) for c in cols}

    t0 = time.perf_counter()
    try:
        execute(job_for(sweep, scenario, paths), todo, workers=workers, dask=dask, on_rows=take, progress=prog)
    finally:
        table.close()
    wall = time.perf_counter() - t0
    written = table.finish(rows)
    nworkers = "dask" if dask is not None else (workers or os.cpu_count() or 1)
    timing = {"runs": len(sweep.runs), "made_now": len(todo), "workers": nworkers, "wall_s": round(wall, 3),
              "run_s_sum": round(sum(walls), 3),
              "run_s_mean": round(sum(walls) / len(walls), 5) if walls else None,
              # CPU seconds of the runs alone: the sweep's time on one free core, less start-up
              "run_cpu_s_sum": round(sum(cpus), 3),
              "load_average": _loadavg()}
    failed = sum(1 for r in rows.values() if r["status"] != "ok")
    (out / "timing.json").write_text(json.dumps(timing, indent=1) + "\n", encoding="utf-8")
    if figures:
        from .sweeping import figures as figs

        figs.write_all(out, out / "results.csv", sweep)
    stream.write(f"sweep: {len(sweep.runs)} runs ({failed} fault/error) in {wall:.1f} s -> "
                 f"{', '.join(str(p) for p in written)}\n")
    return {**timing, "failed": failed}


def _loadavg():
    """The 1-minute load average at the end (a scaling figure means little on a busy machine)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="hmgen sweep", description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=arg_type("sweep"),
                    help="sweep TOML, or a packaged name (e.g. robustness)")
    ap.add_argument("--out", required=True, help="output folder; a partial table there is resumed")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    g.add_argument("--dask", metavar="ADDRESS", help="a Dask scheduler's address, e.g. tcp://host:8786")
    ap.add_argument("--no-figures", action="store_true", help="skip the figures and report.md")
    ap.add_argument("--force", action="store_true", help="write into an --out that holds files that are not a sweep's")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print(f"hmgen sweep: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    try:
        res = run_sweep(args.sweep, args.out, workers=args.workers, dask=args.dask, figures=not args.no_figures,
                        force=args.force)
    except KeyboardInterrupt:
        print(f"hmgen sweep: interrupted; run the same command again to resume from {args.out}",
              file=sys.stderr)
        return 130
    except (HmgenError, FileNotFoundError) as exc:
        print(f"hmgen sweep: {exc}", file=sys.stderr)
        return 2
    if res["failed"]:
        print(f"hmgen sweep: {res['failed']} of {res['runs']} runs faulted or failed (status in "
              f"{Path(args.out) / 'results.csv'}); the table is complete, those rows are marked", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
