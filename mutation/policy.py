"""What the mutation results mean: configuration, equivalent mutants, verdicts, the report.

Pure functions of data (no processes, no cosmic-ray import), so the CI policy
itself is testable (tests/sim/test_metrics_mutation_policy.py).
"""

from __future__ import annotations

import fnmatch
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

POLICIES = ("zero", "baseline")


class ConfigError(ValueError):
    """modules.toml, equivalent.toml or baseline.json breaks a rule; the message names the key."""


# ------------------------------------------------------------------ configuration
@dataclass(frozen=True)
class ModuleSpec:
    path: str                 # module, relative to the repo root
    tests: tuple[str, ...]    # pytest arguments of the scoped selection
    policy: str               # one of POLICIES
    scope: tuple[str, ...] = ()  # function / Class.method names; empty = whole module


def _strings(v, key) -> tuple[str, ...]:
    if not isinstance(v, list) or not v or not all(isinstance(s, str) and s for s in v):
        raise ConfigError(f"{key}: must be a non-empty list of strings, got {v!r}")
    return tuple(v)


def parse_modules(doc: dict, source: str = "modules.toml") -> list[ModuleSpec]:
    mods = doc.get("module")
    if not isinstance(mods, list) or not mods:
        raise ConfigError(f"{source}: module: missing (one [[module]] table per module)")
    out, seen = [], set()
    for i, m in enumerate(mods):
        key = f"{source}: module[{i}]"
        unknown = set(m) - {"path", "tests", "policy", "scope"}
        if unknown:
            raise ConfigError(f"{key}.{sorted(unknown)[0]}: unknown key (expected path, tests, policy, scope)")
        path = m.get("path")
        if not isinstance(path, str) or not path.endswith(".py"):
            raise ConfigError(f"{key}.path: must be a .py file relative to the repo root, got {path!r}")
        if path in seen:
            raise ConfigError(f"{key}.path: {path} listed twice")
        seen.add(path)
        if "tests" not in m:
            raise ConfigError(f"{key}.tests: missing")
        policy = m.get("policy")
        if policy not in POLICIES:
            raise ConfigError(f"{key}.policy: must be one of {', '.join(POLICIES)}, got {policy!r}")
        scope = _strings(m["scope"], f"{key}.scope") if "scope" in m else ()
        out.append(ModuleSpec(path, _strings(m["tests"], f"{key}.tests"), policy, scope))
    return out


def load_modules(path: Path) -> list[ModuleSpec]:
    with open(path, "rb") as fh:
        return parse_modules(tomllib.load(fh), path.name)


@dataclass(frozen=True)
class Equivalent:
    """A survivor that changes no behaviour, identified by what it changes (not by line number).

    ``operator`` and ``mutated`` are fnmatch patterns, so one entry can cover
    every operator swapped into the same expression; ``original`` is exact.
    """

    module: str
    operator: str   # cosmic-ray operator name or pattern, e.g. core/ReplaceBinaryOperator_BitOr_*
    original: str   # the source line before the mutation, stripped
    mutated: str    # the same line after it, stripped (or a pattern)
    reason: str

    def matches(self, module: str, m: "Mutant") -> bool:
        return (module == self.module and m.original == self.original
                and fnmatch.fnmatchcase(m.operator, self.operator) and fnmatch.fnmatchcase(m.mutated, self.mutated))


def parse_equivalents(doc: dict, source: str = "equivalent.toml") -> list[Equivalent]:
    out = []
    for i, e in enumerate(doc.get("equivalent", [])):
        key = f"{source}: equivalent[{i}]"
        for k in ("module", "operator", "original", "mutated", "reason"):
            if not isinstance(e.get(k), str) or not e[k].strip():
                raise ConfigError(f"{key}.{k}: missing or empty")
        out.append(Equivalent(e["module"], e["operator"], e["original"].strip(), e["mutated"].strip(),
                              e["reason"].strip()))
    return out


def load_equivalents(path: Path) -> list[Equivalent]:
    if not path.exists():
        return []
    with open(path, "rb") as fh:
        return parse_equivalents(tomllib.load(fh), path.name)


def load_baseline(path: Path) -> dict:
    if not path.exists():
        return {}
    doc = json.loads(path.read_text(encoding="utf-8"))
    for mod, entry in doc.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("survivors"), int) or entry["survivors"] < 0:
            raise ConfigError(f"{path.name}: {mod}.survivors: must be a non-negative integer")
    return doc


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class Mutant:
    operator: str      # cosmic-ray operator, e.g. core/NumberReplacer
    occurrence: int
    line: int          # 1-based line of the mutation
    function: str      # enclosing definition (cosmic-ray's definition_name)
    outcome: str       # killed | survived | incompetent | skipped | no-test | error
    original: str = ""
    mutated: str = ""
    diff: str = ""


def changed_lines(diff: str) -> tuple[str, str]:
    """The (removed, added) source text of a unified diff, each stripped and joined by newlines."""
    rem, add = [], []
    for ln in diff.splitlines():
        if ln.startswith(("---", "+++")):
            continue
        if ln.startswith("-"):
            rem.append(ln[1:].strip())
        elif ln.startswith("+"):
            add.append(ln[1:].strip())
    return "\n".join(rem), "\n".join(add)


def outcome_of(result: dict | None) -> str:
    """One word for a cosmic-ray WorkResult (as dumped to JSON)."""
    if result is None:
        return "error"  # never run: the session did not finish
    worker = result.get("worker_outcome")
    if worker == "skipped":
        return "skipped"
    if worker == "no-test":
        return "no-test"
    if worker != "normal":
        return "error"
    test = result.get("test_outcome")
    return test if test in ("killed", "survived", "incompetent") else "error"


def mutant_from_dump(item: dict, result: dict | None) -> Mutant:
    m = item["mutations"][0]
    diff = (result or {}).get("diff") or ""
    orig, mut = changed_lines(diff)
    return Mutant(m["operator_name"], int(m["occurrence"]), int(m["start_pos"][0]), m.get("definition_name") or "",
                  outcome_of(result), orig, mut, diff)


@dataclass
class ModuleResult:
    spec: ModuleSpec
    mutants: list[Mutant]
    seconds: float = 0.0
    test_seconds: float = 0.0   # one run of the unmutated selection
    error: str = ""             # set when the module could not be run at all
    equivalent: list[tuple[Mutant, Equivalent]] = field(default_factory=list)
    survivors: list[Mutant] = field(default_factory=list)
    stale: list[Equivalent] = field(default_factory=list)

    def count(self, outcome: str) -> int:
        return sum(m.outcome == outcome for m in self.mutants)

    @property
    def tested(self) -> int:
        """Mutants the tests ran against (scope-filtered ones excluded)."""
        return sum(m.outcome in ("killed", "survived", "incompetent") for m in self.mutants)


def classify(res: ModuleResult, equivalents: list[Equivalent]) -> ModuleResult:
    """Split the survivors into listed-equivalent and real ones; note entries that match nothing."""
    mine = [e for e in equivalents if e.module == res.spec.path]
    used = set()
    res.equivalent, res.survivors = [], []
    for m in res.mutants:
        if m.outcome != "survived":
            continue
        hit = next((e for e in mine if e.matches(res.spec.path, m)), None)
        if hit is None:
            res.survivors.append(m)
        else:
            res.equivalent.append((m, hit))
            used.add(id(hit))
    res.stale = [e for e in mine if id(e) not in used]
    return res


def verdict(res: ModuleResult, baseline: dict) -> tuple[bool, str]:
    """(passes, one-line reason) under the module's policy."""
    n = len(res.survivors)
    if res.error:
        return False, f"could not run: {res.error}"
    if res.count("error"):
        return False, f"{res.count('error')} mutant(s) could not be run"
    if res.tested == 0:
        return False, "no mutant was tested (empty scope?)"
    if res.spec.policy == "zero":
        return (n == 0, "no survivors" if n == 0 else f"{n} survivor(s); policy is zero (kill it or list it in "
                "mutation/equivalent.toml with the reason it is equivalent)")
    entry = baseline.get(res.spec.path)
    if entry is None:
        return False, f"{n} survivor(s) and no baseline in mutation/baseline.json (run with --update-baseline)"
    base = entry["survivors"]
    if n > base:
        return False, f"{n} survivor(s), above the baseline of {base}"
    if n < base:
        return True, f"{n} survivor(s), below the baseline of {base}: lower it with --update-baseline"
    return True, f"{n} survivor(s), at the baseline"


def updated_baseline(baseline: dict, results: list[ModuleResult]) -> dict:
    """The baseline with every 'baseline'-policy module that ran replaced by its measured counts."""
    out = dict(baseline)
    for r in results:
        if r.spec.policy == "baseline" and not r.error:
            out[r.spec.path] = {"mutants": r.tested, "survivors": len(r.survivors)}
    return dict(sorted(out.items()))


# ------------------------------------------------------------------ report
def _cell(s: str) -> str:
    return "`" + s.replace("`", "'").replace("|", "\\|").replace("\n", " / ") + "`" if s else "-"


def render_report(results: list[ModuleResult], baseline: dict) -> str:
    lines = ["# Mutation testing report", "",
             "Written by `make mutate` (mutation/run.py, cosmic-ray). Each mutant is one small change to "
             "the module (an operator, a comparison, a constant); the module's scoped test selection must "
             "fail on it. Policy `zero`: any survivor fails CI unless listed as equivalent in "
             "mutation/equivalent.toml; policy `baseline`: CI fails if survivors rise above "
             "mutation/baseline.json.", "",
             "| module | tests | mutants | killed | survived | equivalent | incompetent | time [s] | policy "
             "| verdict |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        ok, why = verdict(r, baseline)
        lines.append(f"| `{r.spec.path}` | {' '.join(r.spec.tests)} | {r.tested} | {r.count('killed')} | "
                     f"{len(r.survivors)} | {len(r.equivalent)} | {r.count('incompetent')} | {r.seconds:.0f} | "
                     f"{r.spec.policy} | {'pass' if ok else '**FAIL**'}: {why} |")
    lines.append("")
    for r in results:
        lines += [f"## `{r.spec.path}`", ""]
        if r.spec.scope:
            lines += [f"Scope: {', '.join(f'`{s}`' for s in r.spec.scope)}.", ""]
        if r.error:
            lines += [f"Not run: {r.error}", ""]
            continue
        lines += [f"{r.tested} mutants tested ({r.count('skipped')} outside the scope not run); the unmutated "
                  f"selection takes {r.test_seconds:.1f} s.", ""]
        if r.survivors:
            lines += ["### Surviving mutants", "", "| line | function | operator | original | mutated |",
                      "|---|---|---|---|---|"]
            lines += [f"| {m.line} | `{m.function}` | {m.operator} | {_cell(m.original)} | {_cell(m.mutated)} |"
                      for m in r.survivors]
            lines.append("")
        else:
            lines += ["No surviving mutants.", ""]
        if r.equivalent:
            lines += ["### Equivalent mutants (behaviour-preserving, listed in mutation/equivalent.toml)", "",
                      "| line | function | operator | original | mutated | why it is equivalent |",
                      "|---|---|---|---|---|---|"]
            lines += [f"| {m.line} | `{m.function}` | {m.operator} | {_cell(m.original)} | {_cell(m.mutated)} | "
                      f"{e.reason} |" for m, e in r.equivalent]
            lines.append("")
        if r.stale:
            lines += ["### Stale equivalent entries (match no survivor: delete them)", ""]
            lines += [f"- {e.operator}: {_cell(e.original)} -> {_cell(e.mutated)}" for e in r.stale]
            lines.append("")
        bad = [m for m in r.mutants if m.outcome in ("error", "incompetent")]
        if bad:
            lines += ["### Mutants that could not be judged", ""]
            lines += [f"- line {m.line} `{m.function}` {m.operator} #{m.occurrence}: {m.outcome}" for m in bad]
            lines.append("")
    return "\n".join(lines)


def results_json(results: list[ModuleResult], baseline: dict) -> str:
    doc = {}
    for r in results:
        ok, why = verdict(r, baseline)
        doc[r.spec.path] = {
            "tests": list(r.spec.tests), "policy": r.spec.policy, "scope": list(r.spec.scope),
            "mutants": r.tested, "killed": r.count("killed"), "survivors": len(r.survivors),
            "equivalent": len(r.equivalent), "incompetent": r.count("incompetent"),
            "skipped": r.count("skipped"), "errors": r.count("error"), "seconds": round(r.seconds, 1),
            "pass": ok, "verdict": why, "error": r.error or None,
            "surviving": [{"line": m.line, "function": m.function, "operator": m.operator,
                           "original": m.original, "mutated": m.mutated} for m in r.survivors],
        }
    return json.dumps(doc, indent=1, sort_keys=True) + "\n"
