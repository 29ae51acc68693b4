"""Running a sweep's runs on local processes or on Dask, one row per run.

A worker receives :class:`Job` (the base scenario and the library paths)
and a chunk of :class:`~studies.sweeping.spec.RunSpec`; it opens the verified
C loop once per process and returns one row per
run.  Rows depend only on their RunSpec, so the table is the same whatever
ran them: the driver writes them in run order.

A run that faults or raises is a row with ``status`` ``fault`` (the loop
stopped; the metrics cover the samples it made) or ``error`` (it could not
start, e.g. an estimate the library rejects) and its ``message``; the sweep
goes on.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hmgen.runtime.errors import HmgenError
from hmgen.sim.metrics import STATISTICS, case_metrics
from .spec import RunSpec, Sweep, run_inputs

#: Chunks per worker: enough to balance uneven runs and to save progress
#: often, few enough that the per-task overhead (Dask: ~ms) stays small.
CHUNKS_PER_WORKER = 16


@dataclass(frozen=True)
class Job:
    # The base scenario travels with the job (it pickles to a few kB): loading
    # it again in every worker would cost ~1.5 s of parameter-file checks each.
    scenario: object  # sim.scenario.Scenario
    paths: object  # sim.run.Paths (None: the mechanism's build paths)
    nq: int
    param_names: tuple[str, ...]
    distribution: str | None


_CACHE: dict = {}


def _context(job: Job):
    """(base scenario, loop); the loop is opened once per worker process."""
    key = (job.scenario.mechanism, repr(job.paths))
    if key not in _CACHE:
        from hmgen.sim.run import open_loop

        _CACHE[key] = open_loop(job.paths, mechanism=job.scenario.mechanism)
    return job.scenario, _CACHE[key]


def result_columns(nq: int) -> list[str]:
    return ["status", "message", "samples"] + [f"{s}_{j + 1}" for s in STATISTICS for j in range(nq)]


def run_one(scenario, loop, r: RunSpec) -> dict:
    """The result columns of one run (metrics over every sample it made)."""
    nq = scenario.nq
    out = dict.fromkeys(result_columns(nq))
    try:
        sc = replace(scenario, dt=r.dt, horizon=r.horizon, nsteps=int(round(r.horizon / r.dt)))
        base = sc.case(r.case)
        case = replace(base, controller=r.controller, gains=dict(r.gains), boundary_layer=r.boundary_layer,
                       p_model=np.array(r.p_model, dtype=np.float64))
        # The dependent angles feed no metric: record them only at the ends.
        run = loop.run_case(sc, case, raise_on_fault=False, qdep_every=max(1, sc.nsteps))
        # A run that diverged before its fault has huge samples: inf is its honest RMS.
        with np.errstate(over="ignore", invalid="ignore"):
            m = case_metrics(sc, case, run)
    except (HmgenError, ValueError, ArithmeticError) as exc:
        out.update(status="error", message=f"{type(exc).__name__}: {exc}".replace("\n", " "), samples=0)
        return out
    out.update(status="ok" if run.complete else "fault", message="" if run.complete else str(run.fault),
               samples=m["samples"])
    for s in STATISTICS:
        vals = m[s] if m[s] is not None else [None] * nq
        for j in range(nq):
            out[f"{s}_{j + 1}"] = vals[j]
    return out


def run_chunk(job: Job, chunk: list[RunSpec]) -> list[dict]:
    """Rows of ``chunk`` (inputs and results); a worker's whole task."""
    scenario, loop = _context(job)
    sweep_like = _SweepCols(job.nq, job.param_names, job.distribution)
    rows = []
    for r in chunk:
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_one(scenario, loop, r)
        # CPU time does not count the time other processes hold the core: the
        # honest measure of cost on a shared machine.
        res["_wall"], res["_cpu"] = time.perf_counter() - t0, time.process_time() - c0
        rows.append({**run_inputs(r, sweep_like), **res})
    return rows


@dataclass(frozen=True)
class _SweepCols:
    """The part of a Sweep that :func:`run_inputs` reads."""

    nq: int
    param_names: tuple[str, ...]
    distribution: str | None


def job_for(sweep: Sweep, scenario, paths=None) -> Job:
    return Job(scenario, paths, sweep.nq, sweep.param_names, sweep.distribution)


def chunks(runs: list[RunSpec], workers: int) -> list[list[RunSpec]]:
    n = max(1, min(len(runs), workers * CHUNKS_PER_WORKER))
    size = -(-len(runs) // n)
    return [runs[i:i + size] for i in range(0, len(runs), size)]


class Progress:
    """A one-line progress bar on stderr (plain text, redrawn with \\r when it is a terminal)."""

    def __init__(self, total: int, done: int = 0, stream=None, width: int = 30):
        self.total, self.done, self.width = total, done, width
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.start = done
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self._last = -1.0

    def update(self, n: int):
        self.done += n
        now = time.perf_counter() - self.t0
        if not self.tty and self.done < self.total and now - self._last < 5.0:
            return
        self._last = now
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(self.width * frac) + "-" * (self.width - int(self.width * frac))
        rate = (self.done - self.start) / now if now > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        line = f"sweep [{bar}] {self.done}/{self.total} runs, {now:.0f} s, ~{left:.0f} s left"
        self.stream.write(("\r" + line) if self.tty else line + "\n")
        if self.tty and self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()


def execute(job: Job, todo: list[RunSpec], workers: int | None = None, dask: str | None = None,
            on_rows=None, progress: Progress | None = None) -> None:
    """Run ``todo``; call ``on_rows(rows)`` as each chunk finishes (in completion order).

    ``workers``: local processes (default: every core); ``dask``: a
    scheduler address (or a ``distributed.Client``) instead.
    """
    if not todo:
        return
    done = on_rows or (lambda rows: None)
    if dask is not None:
        _execute_dask(job, todo, dask, done, progress)
        return
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        for ch in chunks(todo, 1):
            rows = run_chunk(job, ch)
            done(rows)
            if progress:
                progress.update(len(rows))
        return
    # fork: the workers start in milliseconds and inherit the imported modules;
    # each opens its own loop (ctypes handles do not cross a fork safely).
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_reset_cache) as ex:
        futs = [ex.submit(run_chunk, job, ch) for ch in chunks(todo, workers)]
        try:
            for f in as_completed(futs):
                rows = f.result()
                done(rows)
                if progress:
                    progress.update(len(rows))
        except BaseException:
            for f in futs:
                f.cancel()
            raise


def _reset_cache():
    _CACHE.clear()


def dask_available() -> str | None:
    """None if dask.distributed imports, else why not (for messages and skips)."""
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        return f"dask[distributed] is not installed ({exc}); pip install 'dask[distributed]'"
    return None


#: Seconds to wait for a Dask scheduler to have a worker before giving up.
DASK_WORKER_TIMEOUT = 60.0


def _execute_dask(job: Job, todo: list[RunSpec], address, done, progress):
    why = dask_available()
    if why:
        raise HmgenError(f"--dask: {why}")
    from distributed import Client
    from distributed import as_completed as dask_completed

    own = not isinstance(address, Client)
    try:
        client = Client(address, timeout="20s") if own else address
    except (OSError, TimeoutError, ValueError) as exc:
        raise HmgenError(f"--dask {address}: cannot reach the scheduler ({type(exc).__name__}: {exc})") from None
    try:
        try:
            # A scheduler with no workers would take the tasks and never run them.
            client.wait_for_workers(1, timeout=DASK_WORKER_TIMEOUT)
        except (TimeoutError, OSError) as exc:
            raise HmgenError(f"--dask {address}: the scheduler has no workers after {DASK_WORKER_TIMEOUT:g} s "
                             f"({type(exc).__name__}); start some with `dask worker {address}`") from None
        workers = max(1, sum(client.nthreads().values()))
        parts = chunks(todo, workers)
        futs = client.map(run_chunk, [job] * len(parts), parts, pure=False)
        for f in dask_completed(futs):
            rows = f.result()
            done(rows)
            if progress:
                progress.update(len(rows))
    finally:
        if own:
            client.close()
