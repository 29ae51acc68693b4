"""One namespace: the toolchain imports as hmgen.*, and the hmgen command dispatches."""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import hmgen
from hmgen import cli

REPO = Path(__file__).resolve().parents[2]
CODE = [d for d in hmgen.SUBPACKAGES if (REPO / d).is_dir()]


def _sources():
    for top in [*CODE, "hmgen", "tests", "embedded", "mutation"]:
        yield from sorted((REPO / top).rglob("*.py"))


def test_no_module_imports_a_generic_top_level_name():
    offenders = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            offenders += [f"{path.relative_to(REPO)}:{node.lineno} {n}" for n in names if n.split(".")[0] in CODE]
    assert not offenders, "imports outside the hmgen namespace:\n" + "\n".join(offenders)


@pytest.mark.parametrize("top", CODE)
def test_each_code_folder_is_a_subpackage_of_hmgen(top):
    import importlib
    mod = importlib.import_module(f"hmgen.{top}")
    assert Path(mod.__file__).resolve() == REPO / top / "__init__.py"


def test_public_names_resolve_and_version_is_pyprojects():
    missing = [n for n in hmgen.__all__ if not hasattr(hmgen, n)]
    assert not missing
    declared = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    assert hmgen.__version__ == declared
    assert hmgen.ROOT == REPO and not hmgen.INSTALLED


def test_packaged_scenario_names_resolve_to_files():
    assert hmgen.scenario_path("paper") == REPO / "sim" / "scenarios" / "paper.toml"
    with pytest.raises(FileNotFoundError, match="no_such"):
        hmgen.scenario_path("no_such")


def _hmgen(*args):
    return subprocess.run([sys.executable, "-m", "hmgen", *args], capture_output=True, text=True, cwd=REPO)


def test_help_lists_every_subcommand():
    r = _hmgen("--help")
    assert r.returncode == 0
    listed = {line.split()[0] for line in r.stdout.splitlines() if line.startswith("  ") and line.split()}
    assert set(cli.COMMANDS) | {"scenarios"} <= listed
    assert {"derive", "verify", "sim", "identify", "excite", "design", "sweep", "crosscheck", "bench"} <= listed


def test_unknown_command_is_exit_2_on_stderr():
    r = _hmgen("frobnicate")
    assert r.returncode == 2 and "frobnicate" in r.stderr and not r.stdout
    assert _hmgen().returncode == 2


@pytest.mark.parametrize("command", sorted(cli.COMMANDS))
def test_each_subcommand_has_help(command):
    args = [command, "run", "--help"] if command == "sim" else [command, "--help"]
    r = _hmgen(*args)
    assert r.returncode == 0, r.stderr
    assert "usage" in r.stdout.lower()
