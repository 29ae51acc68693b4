"""Parameter files: keyed on each mechanism's meta.json, every broken rule named."""

from __future__ import annotations

import numpy as np
import pytest

from hmgen.codegen import cbuild
from hmgen.runtime.binding import load_meta
from hmgen.runtime.errors import InvalidParametersError
from hmgen.runtime.params import load_params, param_names, parse_params

PARAMS = cbuild.REPO / "params"

# The paper's Tables 1 and 2 as printed, in the order L1..L5, Lc1..Lc4,
# m1..m4, I1..I4, g (typed from the paper, not from a parameter file).
TABLE1 = {"L1": 0.08, "L2": 0.1, "L3": 0.25, "L4": 0.25, "L5": 0.25, "Lc1": 0.006, "Lc2": 0.028, "Lc3": 0.125,
          "Lc4": 0.125, "m1": 0.91, "m2": 0.28, "m3": 0.38, "m4": 0.38, "I1": 0.000847, "I2": 0.00063,
          "I3": 0.004002, "I4": 0.004002, "g": 9.81}
TABLE2 = {"L1": 0.08, "L2": 0.11, "L3": 0.24, "L4": 0.26, "L5": 0.25, "Lc1": 0.006, "Lc2": 0.025, "Lc3": 0.12,
          "Lc4": 0.13, "m1": 0.90, "m2": 0.29, "m3": 0.39, "m4": 0.37, "I1": 0.0008, "I2": 0.0006, "I3": 0.004,
          "I4": 0.0035, "g": 9.81}


def _meta(name):
    path = cbuild.paths(name).meta
    if not path.exists():
        pytest.skip(f"{path} missing: run `make derive`")
    return load_meta(path)


@pytest.mark.parametrize("file, table", [("table1.toml", TABLE1), ("table2.toml", TABLE2)])
def test_paper_tables_load_in_the_meta_storage_order(file, table):
    meta = _meta("fivebar")
    p = load_params(PARAMS / file, meta=meta)
    assert p.shape == (len(meta["parameters"]),)
    for spec, v in zip(meta["parameters"], p):
        assert v == table[spec["name"]], spec["name"]


@pytest.mark.parametrize("name", ["slidercrank", "fourbar"])
def test_other_mechanisms_files_load_with_their_own_names(name):
    meta = _meta(name)
    p = load_params(PARAMS / f"{name}.toml", name, meta=meta, check_geometry=False)
    assert p.shape == (meta["dimensions"]["np"],)
    assert param_names(name) == tuple(s["name"] for s in meta["parameters"])


def _doc(**change):
    doc = dict(TABLE1, mechanism="fivebar")
    for k, v in change.items():
        if v is None:
            doc.pop(k)
        else:
            doc[k] = v
    return doc


def _raises(doc, *words, mechanism=None, path="bad.toml"):
    with pytest.raises(InvalidParametersError) as ei:
        parse_params(doc, path, mechanism, meta=_meta(mechanism or "fivebar"), check_geometry=False)
    msg = str(ei.value)
    assert msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, msg
    return msg


def test_missing_parameter_is_named_with_its_unit():
    _raises(_doc(m2=None), "m2: missing", "kg")


def test_unknown_key_is_named_and_the_valid_names_listed():
    msg = _raises(_doc(mass2=1.0), "mass2: unknown key")
    for n in TABLE1:
        assert n in msg


def test_length_must_be_positive():
    _raises(_doc(L3=0.0), "L3:", "0.0 m", "a length must be > 0")
    _raises(_doc(L5=-0.1), "L5:", "a length must be > 0")


def test_mass_and_inertia_must_be_non_negative():
    _raises(_doc(m1=-0.91), "m1:", "a mass must be >= 0")
    _raises(_doc(I1=-0.000847), "I1:", "an inertia must be >= 0")


def test_zero_mass_and_negative_offset_are_legal():
    # A counterweighted crank has its mass centre behind the pivot.
    meta = _meta("fivebar")
    p = parse_params(_doc(m3=0.0, Lc1=-0.01), "ok.toml", meta=meta, check_geometry=False)
    names = [s["name"] for s in meta["parameters"]]
    assert p[names.index("m3")] == 0.0 and p[names.index("Lc1")] == -0.01


def test_non_finite_values_are_refused_for_every_role():
    for key in ("L1", "Lc3", "m4", "I2", "g"):
        _raises(_doc(**{key: float("nan")}), f"{key}:", "non-finite")
    _raises(_doc(g=float("inf")), "g:", "non-finite")


def test_wrong_type_is_named():
    _raises(_doc(m1="0.91"), "m1:", "must be a number")
    _raises(_doc(m1=True), "m1:", "must be a number")


def test_mechanism_key_must_match_the_mechanism_loaded_for():
    doc = dict(TABLE1, mechanism="slidercrank")
    with pytest.raises(InvalidParametersError, match="mechanism: the file is for 'slidercrank'"):
        parse_params(doc, "bad.toml", "fivebar", check_geometry=False)


def test_a_five_bar_file_is_refused_for_the_slider_crank():
    meta = _meta("slidercrank")
    with pytest.raises(InvalidParametersError, match="mechanism"):
        load_params(PARAMS / "table1.toml", "slidercrank", meta=meta, check_geometry=False)
    # Without the mechanism key the names themselves do not fit.
    doc = dict(TABLE1)
    with pytest.raises(InvalidParametersError, match="unknown key"):
        parse_params(doc, "bad.toml", "slidercrank", meta=meta, check_geometry=False)


def test_file_without_mechanism_key_defaults_to_the_registry_first(tmp_path):
    path = tmp_path / "plain.toml"
    path.write_text("".join(f"{k} = {v!r}\n" for k, v in TABLE1.items()))
    p = load_params(path, check_geometry=False)
    assert np.array_equal(p, load_params(PARAMS / "table1.toml", check_geometry=False))


def test_unknown_mechanism_is_named():
    with pytest.raises(InvalidParametersError, match="unknown mechanism 'no_such_machine'"):
        parse_params({"mechanism": "no_such_machine"}, "x.toml", check_geometry=False)


def test_unreadable_and_invalid_toml_name_the_file(tmp_path):
    with pytest.raises(InvalidParametersError, match="cannot read"):
        load_params(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("L1 = = 1\n")
    with pytest.raises(InvalidParametersError, match=f"{bad}: not valid TOML"):
        load_params(bad)


def test_binding_names_the_broken_rule_from_the_meta_roles():
    from hmgen.runtime.binding import Library

    paths = cbuild.paths("slidercrank")
    if not paths.lib.exists():
        pytest.skip(f"{paths.lib} missing: run `make lib`")
    lib = Library(paths.lib, paths.meta)
    p = load_params(PARAMS / "slidercrank.toml", lib=lib, check_geometry=False)
    bad = p.copy()
    bad[lib.param_names.index("ms")] = -1.0
    assert lib.parameter_problems(p) == []
    assert any(x.startswith("ms = -1") and "a mass must be >= 0" in x for x in lib.parameter_problems(bad))
