"""One import path: a folder imported by its bare name in a checkout is the
hmgen module itself, so a user's ``module:NAME`` description works with the
deriver's classes, and a spec that names no Mechanism is one line, exit 2."""

from __future__ import annotations

import importlib
import subprocess
import sys

import hmgen
from hmgen.codegen import cbuild


def test_bare_folder_name_is_the_same_module_object():
    # by name, not an import statement: the code itself never imports a bare
    # top-level name (tests/runtime/test_namespace.py)
    bare = importlib.import_module("derive.mechanism")

    import hmgen.derive.mechanism as full

    assert bare is full and bare.Slider is full.Slider


def test_a_description_by_module_path_derives_the_committed_bytes(tmp_path):
    out = tmp_path / "g"
    r = subprocess.run([sys.executable, "-m", "hmgen.codegen", "--mechanism",
                        "derive.mechanisms.slidercrank:SLIDER_CRANK", "--out", str(out), "--quiet"],
                       cwd=cbuild.REPO, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (out / "slidercrank.h").read_bytes() == cbuild.paths("slidercrank").header.read_bytes()


def test_a_spec_that_is_not_a_mechanism_is_one_line_and_exit_2(tmp_path):
    for spec in ("hmgen.codegen.cbuild:FLAGS", "no_such_module:X", "nope"):
        r = subprocess.run([sys.executable, "-m", "hmgen", "derive", "--mechanism", spec, "--out", str(tmp_path / "x")],
                           cwd=cbuild.REPO, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (spec, r.stderr)
        assert spec in r.stderr
        assert not (tmp_path / "x").exists()


def test_package_root_is_the_checkout():
    assert hmgen.ROOT == cbuild.REPO and not hmgen.INSTALLED
