"""runtime.textfile.finite_number, the one number rule of the TOML tables
(design spec, [closed_loop], [cv_motor]): a finite int or float, never a
bool; anything else is the caller's error class naming the key."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from hmgen.runtime.errors import HmgenError
from hmgen.runtime.textfile import finite_number

REPO = Path(__file__).resolve().parents[2]


class _Mine(HmgenError):
    """A caller's own error class: the helper must raise it, not its own."""


LABEL = "spec.toml: [task] rate"


@pytest.mark.parametrize("value", [True, False, math.nan, math.inf, -math.inf, "1.5", [1.5], {"v": 1.5}, None,
                                   10 ** 400])
def test_not_a_finite_number_is_refused_naming_the_key(value):
    with pytest.raises(_Mine, match=r"^spec\.toml: \[task\] rate: must be a finite number, got "):
        finite_number({"rate": value}, "rate", LABEL, _Mine)


@pytest.mark.parametrize("text", ["rate = nan", "rate = inf", "rate = -inf", "rate = true", 'rate = "2"'])
def test_toml_spellings_of_non_numbers_are_refused(text):
    with pytest.raises(_Mine, match="rate: must be a finite number"):
        finite_number(tomllib.loads(text), "rate", LABEL, _Mine)


def test_missing_key_without_default_is_refused_naming_the_key():
    with pytest.raises(_Mine, match=r"^spec\.toml: \[task\] rate: missing$"):
        finite_number({"top": 1.0}, "rate", LABEL, _Mine)


def test_missing_key_with_default_gives_the_default_as_float():
    v = finite_number({}, "rate", LABEL, _Mine, 2)
    assert v == 2.0 and type(v) is float


@pytest.mark.parametrize("value", [0, -3, 1.5, 1e308, -0.0])
def test_finite_numbers_are_returned_as_float(value):
    v = finite_number({"rate": value}, "rate", LABEL, _Mine)
    assert v == value and type(v) is float


# The three readers that share the rule keep their own error class and name
# the file (where they know it), the table and the key.
def test_machine_spec_refuses_a_nan_rate_as_spec_error(tmp_path):
    from hmgen.design.machine.errors import SpecError
    from hmgen.design.machine.spec import load_spec

    src = REPO / "design/specs/fivebar_press.toml"
    bad = tmp_path / "fivebar_press.toml"
    text = src.read_text(encoding="utf-8").replace("\nrate = 1.5", "\nrate = nan", 1)
    bad.write_text(text.replace('params = "../../', f'params = "{REPO}/'), encoding="utf-8")
    with pytest.raises(SpecError, match=r"fivebar_press\.toml: \[task\] rate: must be a finite number, got nan"):
        load_spec(bad)


def test_closed_loop_table_refuses_a_bool_dt_as_spec_error(tmp_path):
    from hmgen.design.closed_loop import check_table
    from hmgen.design.errors import SpecError

    with pytest.raises(SpecError, match=r"^x\.toml: \[closed_loop\] dt: must be a finite number, got True$"):
        check_table({"dt": True}, "x.toml", tmp_path, tmp_path)
    with pytest.raises(SpecError, match=r"^x\.toml: \[closed_loop\.cv_motor\] J: missing$"):
        check_table({"cv_motor": {"k": 2.0}}, "x.toml", tmp_path, tmp_path)


def test_cv_motor_table_refuses_an_infinite_k_as_invalid_scenario():
    from hmgen.runtime.errors import InvalidScenarioError
    from hmgen.sim.cv_motor import parse_cv_motor

    with pytest.raises(InvalidScenarioError, match=r"^cv_motor\.k: must be a finite number, got inf$"):
        parse_cv_motor({"cv_motor": {"joint": "q1", "J": 0.0, "k": math.inf, "omega_sync": 1.5}}, {},
                       ("q1", "q2"), None)
