"""Every way into a tool prints a usage line naming the command a user
types: ``hmgen derive`` and ``hmgen verify`` whether reached through
``hmgen`` or ``python -m``, and the FMI figure script, which no ``hmgen``
command reaches, by its ``python -m`` name (issue 26, item 4)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hmgen.codegen import cbuild


def _usage(*argv, cwd):
    r = subprocess.run([sys.executable, *argv, "--help"], capture_output=True, text=True, cwd=cwd, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout, f"{' '.join(argv)} --help printed nothing"
    return r.stdout.splitlines()[0]


@pytest.mark.parametrize("argv, command", [
    (("-m", "hmgen", "derive"), "hmgen derive"),
    (("-m", "hmgen.codegen"), "hmgen derive"),
    (("-m", "hmgen", "verify"), "hmgen verify"),
    (("-m", "hmgen.verify"), "hmgen verify"),
    (("-m", "hmgen.verify.gate"), "hmgen verify"),
    (("-m", "hmgen", "fmu"), "hmgen fmu"),
    (("-m", "hmgen.fmi.paper_figure"), "python -m hmgen.fmi.paper_figure"),
])
def test_usage_line_names_the_command(argv, command, tmp_path):
    assert _usage(*argv, cwd=tmp_path).startswith(f"usage: {command} ")


def test_checkout_module_form_of_derive_names_hmgen_derive():
    # `python -m codegen` from the checkout is the same tool as `hmgen derive`.
    assert _usage("-m", "codegen", cwd=cbuild.REPO).startswith("usage: hmgen derive ")
