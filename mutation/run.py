"""`make mutate`: mutation testing of the modules whose numbers users read.

For each module of mutation/modules.toml this copies the repository into a
scratch directory (cosmic-ray edits the module on disk, and other work goes
on in the checkout), runs the module's scoped test selection once unmutated,
then lets cosmic-ray apply every mutant there and run the selection against
it.  It writes ``out/mutation/report.md`` and ``results.json`` and exits 1 if
a module breaks its policy (see mutation/policy.py), 2 on a usage or
configuration error.

    python mutation/run.py                      # every module
    python mutation/run.py --module sim/metrics.py
    python mutation/run.py --module sim/report.py --tests "tests/sim/test_report.py -k ratio"
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import policy as P  # noqa: E402  (a sibling file, not an installed package)

#: Per-mutant timeout, in multiples of one unmutated run of the selection: a
#: mutant that turns a loop infinite must be killed, one that is merely slower not.
TIMEOUT_FACTOR, MIN_TIMEOUT = 10.0, 20.0


def log(msg: str):
    print(msg, flush=True)


# ------------------------------------------------------------------ the scratch tree
def make_tree(repo: Path, dest: Path, rev: str | None):
    """The working tree (tracked and untracked, not ignored) or the tree of ``rev``, plus build/."""
    dest.mkdir(parents=True)
    if rev:
        arch = subprocess.run(["git", "-C", str(repo), "archive", "--format=tar", rev], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(dest)], input=arch.stdout, check=True)
    else:
        names = subprocess.run(["git", "-C", str(repo), "ls-files", "-z", "-co", "--exclude-standard"],
                               capture_output=True, check=True).stdout.decode().split("\0")
        for name in filter(None, names):
            src = repo / name
            if src.is_file():  # a tracked file may be deleted in the working tree
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / name)
    # The compiled library and its verification stamp: tests that need them skip or rebuild without.
    if (repo / "build").is_dir():
        shutil.copytree(repo / "build", dest / "build", dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("__pycache__", "*.o"))


def tree_env(tree: Path) -> dict:
    env = dict(os.environ)
    # Stale bytecode could hide a mutant whose source has the same size and mtime.
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    # The venv's editable install points at the checkout: the copy must come first.
    env["PYTHONPATH"] = os.pathsep.join([str(tree)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def module_name(path: str) -> str:
    return "hmgen." + path[:-3].replace("/", ".").removesuffix(".__init__")


def scope_lines(source: str, scope: tuple[str, ...], path: str) -> list[str]:
    """Line ranges ("a-b") of the named top-level functions, classes and Class.method definitions."""
    defs = {}
    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defs[node.name] = node
            if isinstance(node, ast.ClassDef):
                for sub in node.body:
                    if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        defs[f"{node.name}.{sub.name}"] = sub
    out = []
    for name in scope:
        if name not in defs:
            raise P.ConfigError(f"modules.toml: {path}: scope names {name!r}, which {path} does not define")
        n = defs[name]
        first = min([n.lineno] + [d.lineno for d in n.decorator_list])
        out.append(f"{first}-{n.end_lineno}")
    return out


def test_command(python: str, tests: tuple[str, ...]) -> str:
    # -x: the first failure kills the mutant; no cache: runs must not influence each other.
    return shlex.join([python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests])


def cr_config(spec: P.ModuleSpec, command: str, timeout: float, lines: list[str]) -> str:
    cfg = {"module-path": spec.path, "timeout": timeout, "excluded-modules": [], "test-command": command}
    text = "[cosmic-ray]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in cfg.items())
    text += '\n[cosmic-ray.distributor]\nname = "local"\n'
    if lines:
        text += f"\n[cosmic-ray.filters.line-filter]\nlines = {{ {json.dumps(spec.path)} = {json.dumps(lines)} }}\n"
    return text


# ------------------------------------------------------------------ one module
def _dump(py: str, session: Path, env: dict) -> list[tuple[dict, dict | None]]:
    out = subprocess.run([py, "-m", "cosmic_ray.cli", "dump", str(session)], env=env, capture_output=True, text=True,
                         check=True).stdout
    return [tuple(json.loads(ln)) for ln in out.splitlines() if ln.strip()]


SHARD_MARK = "left to another shard"


def exec_sharded(work: Path, tree: Path, session: Path, jobs: int, env: dict) -> list[tuple[dict, dict | None]]:
    """Run the session's pending mutants in ``jobs`` copies of the tree at once; the merged dump.

    cosmic-ray's local distributor is serial and mutates files in place, so each
    shard gets its own tree and its own copy of the session, in which the other
    shards' mutants are marked skipped.
    """
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    py = sys.executable
    pending = [item["job_id"] for item, result in _dump(py, session, env) if result is None]
    jobs = max(1, min(jobs, len(pending)))
    procs = []
    for i in range(jobs):
        t_i = tree if i == 0 else work / f"tree{i}"
        if i:
            shutil.copytree(tree, t_i, symlinks=True)
        s_i = work / f"shard{i}.sqlite"
        shutil.copy2(session, s_i)
        others = [j for k, j in enumerate(pending) if k % jobs != i]
        if others:
            with use_db(str(s_i)) as db:
                db.set_multiple_results(others, WorkResult(output=SHARD_MARK, worker_outcome=WorkerOutcome.SKIPPED))
        e_i = dict(env, PYTHONPATH=env["PYTHONPATH"].replace(str(tree), str(t_i), 1))
        procs.append((s_i, subprocess.Popen([py, "-m", "cosmic_ray.cli", "exec", str(work / "cr.toml"), str(s_i)],
                                            cwd=t_i, env=e_i, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                            text=True)))
    merged = {item["job_id"]: (item, result) for item, result in _dump(py, session, env)}
    for s_i, proc in procs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise subprocess.SubprocessError(f"cosmic-ray exec failed (exit {proc.returncode}): {err.strip()[-500:]}")
        for item, result in _dump(py, s_i, env):
            if not (result and result.get("output") == SHARD_MARK):
                merged[item["job_id"]] = (item, result)
    return list(merged.values())


def run_module(spec: P.ModuleSpec, rev: str | None, keep: bool, jobs: int = 1) -> P.ModuleResult:
    t0 = time.monotonic()
    py = sys.executable
    work = Path(tempfile.mkdtemp(prefix="hmgen-mutate-"))
    res = P.ModuleResult(spec, [])
    try:
        tree = work / "tree"
        make_tree(REPO, tree, rev)
        if not (tree / spec.path).is_file():
            res.error = f"{spec.path} does not exist" + (f" at {rev}" if rev else "")
            return res
        env = tree_env(tree)
        run = lambda cmd, **kw: subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, **kw)  # noqa: E731
        where = run([py, "-c", f"import {module_name(spec.path)} as m; print(m.__file__)"])
        if where.returncode != 0 or Path(where.stdout.strip()).resolve() != (tree / spec.path).resolve():
            res.error = f"the copy's {spec.path} is not the one imported: {where.stdout.strip() or where.stderr[-300:]}"
            return res
        cmd = test_command(py, spec.tests)
        t1 = time.monotonic()
        base = run(shlex.split(cmd), timeout=1800)
        res.test_seconds = time.monotonic() - t1
        if base.returncode != 0:
            tail = (base.stdout + base.stderr).strip().splitlines()[-3:]
            res.error = f"the test selection fails on the unmutated code (exit {base.returncode}): " + " / ".join(tail)
            return res
        lines = scope_lines((tree / spec.path).read_text(encoding="utf-8"), spec.scope, spec.path) \
            if spec.scope else []
        timeout = max(MIN_TIMEOUT, TIMEOUT_FACTOR * res.test_seconds)
        (work / "cr.toml").write_text(cr_config(spec, cmd, timeout, lines), encoding="utf-8")
        session = work / "session.sqlite"
        steps = [[py, "-m", "cosmic_ray.cli", "init", str(work / "cr.toml"), str(session)]]
        if lines:
            steps.append([py, "-m", "cosmic_ray.tools.filters.line_filter", str(session), "--config",
                          str(work / "cr.toml")])
        for step in steps:
            done = run(step)
            if done.returncode != 0:
                res.error = f"{' '.join(step[2:4])} failed (exit {done.returncode}): {done.stderr.strip()[-500:]}"
                return res
        rows = exec_sharded(work, tree, session, jobs, env)
        res.mutants = sorted((P.mutant_from_dump(item, result) for item, result in rows),
                             key=lambda m: (m.line, m.operator, m.occurrence))
        log(f"  {spec.path}: {len(res.mutants)} mutants done in {time.monotonic() - t0:.0f} s")
        return res
    except (OSError, subprocess.SubprocessError, P.ConfigError, SyntaxError, ValueError) as exc:
        # One module that cannot be run must not hide the others' results.
        detail = exc.stderr.decode(errors="replace").strip() if isinstance(getattr(exc, "stderr", None), bytes) else ""
        res.error = f"{type(exc).__name__}: {exc}" + (f" ({detail[-300:]})" if detail else "")
        return res
    finally:
        res.seconds = time.monotonic() - t0
        if keep:
            log(f"  kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


# ------------------------------------------------------------------ command line
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="mutation/run.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=Path, default=HERE / "modules.toml")
    ap.add_argument("--module", action="append", default=[], metavar="PATH",
                    help="run only this module of the config (repeatable)")
    ap.add_argument("--tests", help="pytest arguments replacing the module's selection (one --module only)")
    ap.add_argument("--rev", help="mutate the committed tree of this git revision instead of the working tree")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "mutation")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="mutants run at the same time, each in its own copy of the tree (default: CPU count)")
    ap.add_argument("--update-baseline", action="store_true",
                    help="write the measured survivors of 'baseline'-policy modules to baseline.json")
    ap.add_argument("--keep", action="store_true", help="keep the scratch directories")
    a = ap.parse_args(argv)
    try:
        specs = P.load_modules(a.config)
        equivalents = P.load_equivalents(a.config.parent / "equivalent.toml")
        baseline_path = a.config.parent / "baseline.json"
        baseline = P.load_baseline(baseline_path)
        if a.module:
            known = {s.path: s for s in specs}
            unknown = [m for m in a.module if m not in known]
            if unknown:
                raise P.ConfigError(f"--module {unknown[0]}: not in {a.config.name} "
                                    f"(known: {', '.join(known)})")
            specs = [known[m] for m in a.module]
        if a.tests is not None:
            if len(specs) != 1:
                raise P.ConfigError("--tests: needs exactly one --module")
            specs = [P.ModuleSpec(specs[0].path, tuple(shlex.split(a.tests)), specs[0].policy, specs[0].scope)]
        if a.jobs < 1:
            raise P.ConfigError(f"--jobs: must be at least 1, got {a.jobs}")
    except (P.ConfigError, OSError, ValueError) as exc:
        print(f"mutation/run.py: {exc}", file=sys.stderr)
        return 2

    for s in specs:
        log(f"mutate {s.path} against {' '.join(s.tests)} (policy {s.policy})")
    # Modules one after the other, each spread over --jobs shards.
    results = [P.classify(run_module(s, a.rev, a.keep, a.jobs), equivalents) for s in specs]

    if a.update_baseline:
        baseline = P.updated_baseline(baseline, results)
        baseline_path.write_text(json.dumps(baseline, indent=1, sort_keys=True) + "\n", encoding="utf-8")
        log(f"wrote {baseline_path}")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "report.md").write_text(P.render_report(results, baseline), encoding="utf-8")
    (a.out / "results.json").write_text(P.results_json(results, baseline), encoding="utf-8")

    failed = False
    for r in results:
        ok, why = P.verdict(r, baseline)
        failed |= not ok
        log(f"{'pass' if ok else 'FAIL'} {r.spec.path}: {r.tested} mutants, {r.count('killed')} killed, "
            f"{len(r.survivors)} survived, {len(r.equivalent)} equivalent ({r.seconds:.0f} s): {why}")
        for m in r.survivors:
            log(f"    survivor line {m.line} {m.function} {m.operator}: {m.original!r} -> {m.mutated!r}")
    log(f"report: {a.out / 'report.md'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
