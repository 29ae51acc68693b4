"""The measured CSV's header carries each column's unit from the meta's
coordinate records, and a reader refuses a unit that is not the column's,
naming it (issue 26, item 3: CSV headers)."""

from __future__ import annotations

import numpy as np
import pytest

from hmgen.ident import identify
from hmgen.ident.identification import data
from hmgen.runtime.measured_csv import UnknownUnitError, coordinate_units, header, write_csv
from tests.conftest import PARAMS

N = 400


def _samples():
    t = np.arange(N) * 1e-3
    q = np.column_stack([0.4 + 0.3 * np.sin(2 * np.pi * t), 1.2 + 0.2 * np.cos(2 * np.pi * t)])
    tau = np.column_stack([0.1 * np.sin(3 * t), 0.2 * np.cos(5 * t)])
    return t, q, tau


def _with_header(path, cells):
    t, q, tau = _samples()
    rows = "".join(",".join(repr(float(x)) for x in (a, *b, *c)) + "\n" for a, b, c in zip(t, q, tau))
    path.write_text(",".join(cells) + "\n" + rows)
    return path


def test_written_header_names_each_columns_unit_and_reads_back(tmp_path):
    path = write_csv(tmp_path / "m.csv", *_samples(), ("q1", "q2"))
    assert path.read_text().splitlines()[0] == "t [s],q1 [rad],q2 [rad],tau1 [N m],tau2 [N m]"
    m = data.read_csv(path, ("q1", "q2"))
    assert m.q_names == ("q1", "q2") and m.tau_names == ("tau1", "tau2")
    np.testing.assert_array_equal(m.q, _samples()[1])
    assert not any("units" in n for n in m.notes)


def test_displacement_coordinate_gets_metres_and_a_force_in_newtons():
    meta = {"coordinates": [{"name": "s", "unit": "m"}, {"name": "q2", "unit": "rad"}]}
    units = coordinate_units(meta, ("s", "q2"))
    assert units == ("m", "rad")
    assert header(("s", "q2"), units) == ["t [s]", "s [m]", "q2 [rad]", "tau1 [N]", "tau2 [N m]"]


def test_a_unit_with_no_generalised_force_is_refused_by_name():
    with pytest.raises(UnknownUnitError, match=r"coordinate q1: unit 'deg'"):
        header(("q1",), ("deg",))


@pytest.mark.parametrize("cells, column, given, needed", [
    (["t [s]", "q1 [deg]", "q2 [deg]", "tau1 [N m]", "tau2 [N m]"], "q1", "deg", "rad"),
    (["t [ms]", "q1 [rad]", "q2 [rad]", "tau1 [N m]", "tau2 [N m]"], "t", "ms", "s"),
    (["t [s]", "q1 [rad]", "q2 [rad]", "tau1 [N m]", "tau2 [N mm]"], "tau2", "N mm", "N m"),
    (["t [s]", "q1 [rad]", "q2 [m]", "tau1 [N m]", "tau2 [N]"], "q2", "m", "rad"),
])
def test_header_unit_other_than_the_columns_is_refused_naming_it(cells, column, given, needed, tmp_path):
    with pytest.raises(data.DataError, match=rf"column {column} is in \[{given}\], identification needs "
                                             rf"\[{needed}\]"):
        data.read_csv(_with_header(tmp_path / "m.csv", cells), ("q1", "q2"))


def test_units_written_as_a_product_in_another_spelling_are_the_same_unit(tmp_path):
    cells = ["t[s]", "q1 [ rad ]", "q2 [rad]", "tau1 [N*m]", "tau2 [N.m]"]
    m = data.read_csv(_with_header(tmp_path / "m.csv", cells), ("q1", "q2"))
    assert m.tau.shape == (N, 2)


def test_bare_header_is_read_as_si_with_a_note(tmp_path):
    m = data.read_csv(_with_header(tmp_path / "m.csv", ["t", "q1", "q2", "tau1", "tau2"]), ("q1", "q2"))
    assert any("no units" in n and "tau1 [N m]" in n for n in m.notes), m.notes


def test_identify_refuses_a_degrees_header_in_one_line_with_exit_2(tmp_path, capsys):
    csv = _with_header(tmp_path / "m.csv", ["t [s]", "q1 [deg]", "q2 [deg]", "tau1 [N m]", "tau2 [N m]"])
    rc = identify.main(["--data", str(csv), "--geometry", str(PARAMS / "table1.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "q1 is in [deg]" in err, err
    assert not (tmp_path / "o").exists()
