"""``hmgen identify``: option values and data no identification can use are
refused in one line (exit 2) before any work; a failed write exits 4; nothing
half-written is left behind; a BOM before the header is accepted (issue 26,
item 5)."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

from hmgen.ident import identify
from hmgen.ident.identification import data
from tests.conftest import PARAMS

GEOMETRY = str(PARAMS / "table1.toml")


def _csv(path, tau=None, bom=False, n=2000):
    t = np.arange(n) * 1e-3
    q = np.column_stack([0.4 + 0.3 * np.sin(2 * np.pi * t), 1.2 + 0.2 * np.cos(2 * np.pi * t)])
    if tau is None:
        tau = np.column_stack([0.1 * np.sin(3 * t), 0.2 * np.cos(5 * t)])
    text = "t,q1,q2,tau1,tau2\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g},{d:.17g},{e:.17g}\n"
                                           for a, b, c, d, e in zip(t, q[:, 0], q[:, 1], tau[:, 0], tau[:, 1]))
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


def _main(capsys, *argv):
    rc = identify.main(list(map(str, argv)))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


@pytest.mark.parametrize("option, value, words", [
    ("--decimation", "0", ("--decimation", ">= 1")),
    ("--decimation", "-3", ("--decimation",)),
    ("--coulomb-eps", "nan", ("--coulomb-eps", "finite")),
    ("--coulomb-eps", "inf", ("--coulomb-eps",)),
    ("--cutoff", "nan", ("--cutoff",)),
    ("--cutoff", "0", ("--cutoff",)),
])
def test_unusable_option_is_refused_in_one_line_and_leaves_nothing(option, value, words, tmp_path, capsys):
    csv = _csv(tmp_path / "m.csv")
    rc, err = _main(capsys, "--data", csv, "--geometry", GEOMETRY, "--out", tmp_path / "out", option, value)
    assert rc == 2 and err.count("\n") == 1, err
    for w in words:
        assert w in err
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]


def test_out_that_is_a_file_is_refused_before_any_work(tmp_path, capsys):
    csv = _csv(tmp_path / "m.csv")
    (tmp_path / "f").write_text("mine")
    rc, err = _main(capsys, "--data", csv, "--geometry", GEOMETRY, "--out", tmp_path / "f")
    assert rc == 2 and "not a folder" in err and err.count("\n") == 1, err
    assert (tmp_path / "f").read_text() == "mine"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_in_a_read_only_folder_is_refused(tmp_path, capsys):
    csv = _csv(tmp_path / "m.csv")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc, err = _main(capsys, "--data", csv, "--geometry", GEOMETRY, "--out", ro / "out")
    finally:
        ro.chmod(0o700)
    assert rc == 2 and "cannot be written" in err, err
    assert list(ro.iterdir()) == []


def test_all_zero_torques_are_refused_in_one_line(tmp_path, capfd):
    csv = _csv(tmp_path / "m.csv", tau=np.zeros((2000, 2)))
    rc = identify.main(["--data", str(csv), "--geometry", GEOMETRY, "--out", str(tmp_path / "out")])
    out, err = capfd.readouterr()
    assert rc == 2 and "tau1" in err and "constant" in err, err
    assert err.count("\n") == 1 and "DLASCL" not in out + err
    assert not (tmp_path / "out").exists()


def test_a_failed_write_exits_4_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    from hmgen.ident.identification import outputs

    def full_disk(out, *a, **k):
        (out / "identified.json").write_text("{")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "write", full_disk)
    monkeypatch.setattr(identify.pipeline, "identify", lambda *a, **k: SimpleNamespace(consistency=None))
    csv = _csv(tmp_path / "m.csv")
    rc, err = _main(capsys, "--data", csv, "--geometry", GEOMETRY, "--out", tmp_path / "out")
    assert rc == 4 and "No space left" in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "out") == ["m.csv"]


def test_bom_before_the_csv_header_is_accepted(tmp_path):
    m = data.read_csv(_csv(tmp_path / "m.csv", bom=True), ("q1", "q2"))
    assert m.q.shape == (2000, 2) and m.tau_names == ("tau1", "tau2")


@pytest.mark.parametrize("make, words", [
    (lambda d: (d / "dir").mkdir() or d / "dir", ("--out", "folder")),
    (lambda d: d / "missing" / "x.toml", ("--out", "does not exist")),
])
def test_excite_out_that_cannot_be_written_is_refused_before_the_optimisation(make, words, tmp_path, capsys,
                                                                              monkeypatch):
    from hmgen.ident import excite

    monkeypatch.setattr(excite, "design", lambda *a, **k: pytest.fail("optimised before checking --out"))
    out = make(tmp_path)
    rc = excite.main(["--params", GEOMETRY, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err


def _edited_csv(path, edit):
    t = np.arange(2000) * 1e-3
    q = np.column_stack([0.4 + 3.0 * t, 1.2 + 0.2 * np.cos(2 * np.pi * t)])
    tau = np.column_stack([0.1 * np.sin(3 * t), 0.2 * np.cos(5 * t)])
    t, q = edit(t, q)
    rows = "".join(f"{a:.17g},{b:.17g},{c:.17g},{d:.17g},{e:.17g}\n"
                   for a, b, c, d, e in zip(t, q[:, 0], q[:, 1], tau[:, 0], tau[:, 1]))
    path.write_text("t,q1,q2,tau1,tau2\n" + rows)
    return path


@pytest.mark.parametrize("edit, words", [
    (lambda t, q: (t, np.column_stack([np.angle(np.exp(1j * q[:, 0])), q[:, 1]])), ("q1", "wrapped")),
    (lambda t, q: (t * 1000.0, q), ("t", "milliseconds")),
    # a crank at 10 rad/s logged in degrees (573 deg/s); a slow motion in degrees is not caught
    (lambda t, q: (t, np.degrees(np.column_stack([0.4 + 10.0 * t, q[:, 1]]))), ("degrees",)),
])
def test_data_in_the_wrong_unit_is_refused_naming_the_likely_cause(edit, words, tmp_path, capsys):
    csv = _edited_csv(tmp_path / "m.csv", edit)
    rc, err = _main(capsys, "--data", csv, "--geometry", GEOMETRY, "--out", tmp_path / "out")
    assert rc == 2 and err.count("\n") == 1, err
    for w in words:
        assert w in err
    assert not (tmp_path / "out").exists()


def test_data_in_the_right_units_passes_the_unit_checks(tmp_path):
    meas = data.read_csv(_edited_csv(tmp_path / "m.csv", lambda t, q: (t, q)), ("q1", "q2"))
    identify.check_units(meas)
