"""The trust boundary: every door to the C refuses sources the gate has not stamped.

The committed sources are copied, one byte of one body is changed, and the
real build (library and stamp) is pointed at the copy: the stamp no longer
matches, so the binding, the C loop and every tool above them refuse, and the
CLI says so in one line with exit 2.
"""

from __future__ import annotations

import re
import shutil

import pytest

import hmgen
from hmgen.codegen import cbuild
from hmgen.runtime import binding
from hmgen.runtime.errors import UnverifiedLibraryError
from hmgen.sim import cloop

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")

NAME = "fivebar"


@pytest.fixture
def tampered(tmp_path, monkeypatch):
    """generated/ copied to tmp_path, the five-bar's mass-matrix body changed by one digit."""
    real = cbuild.paths(NAME)
    if not real.stamp.exists() or not real.lib.exists():
        pytest.skip("run `make verify` first: this test needs the stamped build")
    gen = tmp_path / "generated"
    for name in cbuild.mechanisms():
        shutil.copytree(cbuild.paths(name).generated, gen / name)
    body = gen / NAME / f"{NAME}_bodies.inc"
    text = body.read_text(encoding="utf-8")
    m = re.search(r"\d\.(\d{16})e[-+]\d\d", text)  # the first literal constant of a body
    i = m.start(1) + 15  # its last digit: a relative change of ~1e-16, as small as a change can be
    body.write_text(text[:i] + ("8" if text[i] != "8" else "9") + text[i + 1:], encoding="utf-8")
    monkeypatch.setattr(cbuild, "GENERATED", gen)
    return cbuild.paths(NAME)


def test_untampered_copy_loads(tmp_path, monkeypatch):
    # the control: the same copy without the change is accepted
    real = cbuild.paths(NAME)
    if not real.stamp.exists():
        pytest.skip("run `make verify` first")
    gen = tmp_path / "generated"
    shutil.copytree(real.generated, gen / NAME)
    monkeypatch.setattr(cbuild, "GENERATED", gen)
    assert hmgen.library(NAME).stamp["generated_sha256"]


def test_library_refuses_tampered_sources(tampered):
    with pytest.raises(UnverifiedLibraryError, match="verification stamp"):
        hmgen.library(NAME)


def test_library_refuses_a_missing_stamp(tmp_path):
    real = cbuild.paths(NAME)
    lib = shutil.copy2(real.lib, tmp_path / real.lib.name)  # no stamp beside it
    with pytest.raises(UnverifiedLibraryError, match="no verification stamp"):
        binding.Library(lib, real.meta)


def test_the_named_door_loads_unverified_builds_and_says_who(tmp_path):
    real = cbuild.paths(NAME)
    lib = shutil.copy2(real.lib, tmp_path / real.lib.name)
    got = binding.unverified_library(lib, real.meta, who="this test")
    assert got.stamp is None and got.trusted_as == "this test"
    with pytest.raises(ValueError):
        binding.unverified_library(lib, real.meta, who="")


def test_c_loop_refuses_tampered_sources(tampered):
    with pytest.raises(UnverifiedLibraryError):
        cloop.default_loop(NAME)


@pytest.mark.parametrize("argv", [
    ["identify", "--data", "no.csv", "--geometry", str(cbuild.REPO / "params" / "table1.toml"), "--out", "OUT"],
    ["design", str(cbuild.REPO / "design" / "specs" / "fivebar_dwell.toml"), "--out", "OUT"],
    ["sweep", str(cbuild.REPO / "studies" / "sweeps" / "robustness.toml"), "--out", "OUT"],
    ["sim", "run", "paper", "--out", "OUT"],
], ids=["identify", "design", "sweep", "sim-run"])
def test_every_tool_refuses_tampered_sources(tampered, tmp_path, capsys, argv):
    from hmgen import cli

    argv = [str(tmp_path / "out") if a == "OUT" else a for a in argv]
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "stamp" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
