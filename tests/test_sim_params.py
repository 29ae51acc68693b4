"""Parameter files: the shipped tables load, and every broken rule is named."""

from __future__ import annotations

import numpy as np
import pytest

from sim.errors import InvalidParametersError
from sim.params import PARAM_NAMES, load_params
from sim._testkit import PARAMS

TABLE1 = [0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125, 0.91, 0.28, 0.38, 0.38,
          0.000847, 0.00063, 0.004002, 0.004002, 9.81]
TABLE2 = [0.08, 0.11, 0.24, 0.26, 0.25, 0.006, 0.025, 0.12, 0.13, 0.90, 0.29, 0.39, 0.37,
          0.0008, 0.0006, 0.004, 0.0035, 9.81]


def test_table1_and_table2_load_in_library_order():
    assert len(PARAM_NAMES) == 18
    np.testing.assert_array_equal(load_params(PARAMS / "table1.toml"), TABLE1)
    np.testing.assert_array_equal(load_params(PARAMS / "table2.toml"), TABLE2)


def _edited(tmp_path, old: str, new: str, name="bad.toml"):
    text = (PARAMS / "table1.toml").read_text()
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


def _raises(path, *words):
    with pytest.raises(InvalidParametersError) as ei:
        load_params(path)
    msg = str(ei.value)
    assert str(path) in msg, msg
    for w in words:
        assert w in msg, msg
    return msg


def test_missing_field_names_file_field_and_rule(tmp_path):
    _raises(_edited(tmp_path, "m = 0.28      # kg\n", ""), "link.2.m", "missing")


def test_missing_link_names_the_link(tmp_path):
    _raises(_edited(tmp_path, "[link.5]\nL = 0.25      # m\n", ""), "link.5", "missing")


def test_missing_g(tmp_path):
    _raises(_edited(tmp_path, "g = 9.81 # m/s^2\n", ""), "g", "missing")


def test_unknown_key_in_link(tmp_path):
    _raises(_edited(tmp_path, "I = 0.00063   # kg m^2\n", "I = 0.00063\nmass = 1.0\n"), "link.2.mass", "unknown key")


def test_unknown_key_on_ground_link(tmp_path):
    _raises(_edited(tmp_path, "[link.5]\nL = 0.25", "[link.5]\nm = 1.0\nL = 0.25"), "link.5.m", "unknown key")


def test_unknown_top_level_key(tmp_path):
    _raises(_edited(tmp_path, "g = 9.81", "gravity = 9.81\ng = 9.81"), "gravity", "unknown key")


def test_non_finite_value(tmp_path):
    _raises(_edited(tmp_path, "Lc = 0.125    # m", "Lc = nan"), "link.3.Lc", "non-finite")


def test_non_positive_length(tmp_path):
    _raises(_edited(tmp_path, "L = 0.25      # m\nLc = 0.125", "L = 0.0\nLc = 0.125"), "link.3.L", "non-positive length")


def test_negative_mass(tmp_path):
    _raises(_edited(tmp_path, "m = 0.91", "m = -0.91"), "link.1.m", "negative mass")


def test_negative_inertia(tmp_path):
    _raises(_edited(tmp_path, "I = 0.000847", "I = -0.000847"), "link.1.I", "negative inertia")


def test_wrong_type(tmp_path):
    _raises(_edited(tmp_path, "m = 0.91", 'm = "0.91"'), "link.1.m", "must be a number")


def test_unreadable_file_names_the_file(tmp_path):
    _raises(tmp_path / "nope.toml", "cannot read")
