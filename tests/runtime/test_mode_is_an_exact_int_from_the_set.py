"""A Python call's assembly mode is an exact int from the mechanism's set
(meta.json ``modes`` -> ``values``); anything else is a typed error naming
the function and the allowed values, before the C is called."""

import numpy as np
import pytest

from hmgen.runtime.errors import HmgenError, InvalidModeError, ModeArgumentError
from tests.conftest import binding



@pytest.mark.parametrize("bad", [1.9, 1.0, "1", 2**32 + 1, 2**64 + 1, True, np.bool_(True), None, 2, -2])
def test_a_mode_that_is_not_an_int_of_the_set_is_refused(fb, bad):
    q = np.array([0.4, 1.2])
    with pytest.raises(ModeArgumentError) as ei:
        fb.mass_matrix(fb_params(fb), bad, q)
    err = ei.value
    assert isinstance(err, HmgenError)
    text = str(err)
    assert "fivebar_mass_matrix" in text and isinstance(err, InvalidModeError)
    assert "+1" in text and "-1" in text
    assert repr(bad) in text


def fb_params(lib):
    from hmgen.runtime.params import load_params
    from hmgen import data_path

    return load_params(data_path("params/table1.toml"))


@pytest.mark.parametrize("good", [1, -1, np.int64(1), np.int32(-1)])
def test_an_int_of_the_set_is_taken_as_that_mode(fb, good):
    q = np.array([0.4, 1.2])
    p = fb_params(fb)
    D = fb.mass_matrix(p, good, q)
    # the same mode through a plain int gives the same matrix, and the other mode another one
    assert np.array_equal(D, fb.mass_matrix(p, int(good), q))
    assert not np.array_equal(fb.dependent_angles(p, int(good), q), fb.dependent_angles(p, -int(good), q))


def test_a_bitmask_mechanism_lists_its_own_modes(verified):
    lib = binding(verified("sevenbar"))
    allowed = lib.meta["modes"]["values"]
    assert sorted(allowed) == [0, 1, 2, 3]
    with pytest.raises(ModeArgumentError) as ei:
        lib.mass_matrix(np.ones(lib.np), 4, np.zeros(lib.nq))
    assert "0, 1, 2, 3" in str(ei.value)
    with pytest.raises(ModeArgumentError):
        lib.mass_matrix(np.ones(lib.np), -1, np.zeros(lib.nq))
