"""``hmgen identify`` compares the fit's residual with the measurement noise,
estimated from the raw torques, and refuses data the model does not explain,
naming the likely cause (issue 26, bad input: q1 and q2 swapped, other link
lengths than the geometry file's, a five-bar record identified as the
seven-bar).  The records are simulated with the C library's inverse dynamics
and the sensor channel, then spoiled the way a user would spoil them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hmgen.ident import identify
from hmgen.ident.identification import consistency, data
from hmgen.runtime.binding import library
from tests.conftest import PARAMS
from tests.ident.test_identify import TRUE, simulate

GEOMETRY = PARAMS / "table1.toml"


@pytest.fixture(scope="module")
def lib():
    return library("fivebar")


@pytest.fixture(scope="module")
def batch():
    from hmgen.runtime.batch import Batch
    return Batch()


def _record(lib, batch, path, values=TRUE, seed=3, spoil=lambda t, q, tau: (t, q, tau)):
    t, q, tau = spoil(*simulate(lib, batch, seed, values=values))
    return data.write_csv(path, t, q, tau, lib.q_names)


def _identify(capsys, csv, out, *extra, geometry=GEOMETRY):
    rc = identify.main(["--data", str(csv), "--geometry", str(geometry), "--out", str(out), *map(str, extra)])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


def _off(name, factor):
    values = dict(TRUE)
    values[name] *= factor
    return values


def test_data_from_the_machine_pass_with_the_residual_at_the_noise(lib, batch, tmp_path, capsys):
    csv = _record(lib, batch, tmp_path / "m.csv")
    rc, err = _identify(capsys, csv, tmp_path / "out")
    assert rc == 0 and "warning" not in err, err
    noise = json.loads((tmp_path / "out" / "identified.json").read_text())["measurement_noise"]
    assert noise["consistent"] and noise["cause"] is None
    # the estimate sees the simulated sigma (0.02, 0.03 N m), and the residual is that noise
    assert np.allclose(list(noise["sigma"].values()), [0.02, 0.03], rtol=0.1), noise
    assert all(0.8 < r < 1.15 for r in noise["residual_to_noise"].values()), noise


@pytest.mark.parametrize("spoil, words", [
    (lambda t, q, tau: (t, q[:, ::-1], tau), ("columns q1 and q2 look swapped", "fix the CSV header")),
    (lambda t, q, tau: (t, q, tau[:, ::-1]), ("columns tau1 and tau2 look swapped",)),
    (lambda t, q, tau: (t, q, np.vstack([np.repeat(tau[:1], 6, axis=0), tau[:-6]])),
     ("torque columns lag the angles by 6 samples",)),
], ids=["q-swapped", "tau-swapped", "torque-delayed"])
def test_spoilt_columns_are_refused_naming_what_was_done_to_them(spoil, words, lib, batch, tmp_path, capsys):
    csv = _record(lib, batch, tmp_path / "m.csv", spoil=spoil)
    rc, err = _identify(capsys, csv, tmp_path / "out")
    assert rc == 2 and err.count("\n") == 1, err
    assert "x the residual the torque noise explains" in err and "--accept-misfit" in err
    for w in words:
        assert w in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("length, factor", [("L3", 1.04), ("L4", 0.96), ("L5", 1.04)])
def test_a_machine_with_other_link_lengths_is_refused_naming_the_length(length, factor, lib, batch, tmp_path,
                                                                      capsys):
    csv = _record(lib, batch, tmp_path / "m.csv", values=_off(length, factor))
    rc, err = _identify(capsys, csv, tmp_path / "out")
    assert rc == 2 and err.count("\n") == 1, err
    assert "link lengths do not match the machine" in err, err
    # the first length named is the one that is off, with the right sign
    named = err.split(" with ", 1)[1]
    assert named.startswith(f"{length} {'+' if factor > 1 else '-'}"), err
    assert not (tmp_path / "identified.toml").exists() and not (tmp_path / "out").exists()


def test_a_five_bar_record_identified_as_the_seven_bar_names_the_mechanism(lib, batch, tmp_path, capsys):
    csv = _record(lib, batch, tmp_path / "m.csv")
    rc, err = _identify(capsys, csv, tmp_path / "out", "--mechanism", "sevenbar",
                        geometry=PARAMS / "sevenbar.toml")
    assert rc == 2 and err.count("\n") == 1, err
    assert "is the record from a sevenbar?" in err and "wrong --mechanism" in err, err


def test_accept_misfit_writes_the_results_and_says_they_are_biased(lib, batch, tmp_path, capsys):
    csv = _record(lib, batch, tmp_path / "m.csv", values=_off("L3", 1.04))
    rc, err = _identify(capsys, csv, tmp_path / "out", "--accept-misfit")
    assert rc == 0 and "warning:" in err and "L3" in err, err
    doc = json.loads((tmp_path / "out" / "identified.json").read_text())
    assert doc["measurement_noise"]["consistent"] is False and "L3" in doc["measurement_noise"]["cause"]
    assert "noise_sigma" not in doc and "residual_sigma" in doc
    assert "estimates are biased" in (tmp_path / "out" / "report.md").read_text()


def test_noise_estimate_recovers_white_noise_under_a_smooth_signal():
    rng = np.random.default_rng(0)
    t = np.arange(20000) * 1e-3
    tau = np.column_stack([np.sin(2 * np.pi * t), 3 * np.cos(5 * t)]) + rng.standard_normal((t.size, 2)) * [0.01, 0.1]
    assert np.allclose(consistency.torque_noise(tau), [0.01, 0.1], rtol=0.05)


def test_accept_misfit_on_a_badly_delayed_record_reports_no_realisation_instead_of_crashing(lib, batch, tmp_path,
                                                                                             capsys):
    # 10 samples late, the estimate sits where the realiser's polishing step
    # left the physical set; the library's refusal surfaced as a traceback
    late = lambda t, q, tau: (t, q, np.vstack([np.repeat(tau[:1], 10, axis=0), tau[:-10]]))  # noqa: E731
    csv = _record(lib, batch, tmp_path / "m.csv", spoil=late)
    rc, err = _identify(capsys, csv, tmp_path / "out", "--accept-misfit")
    # before: exit 2, "fivebar_base_parameters returned -3 (... I2 = -0.00023 kg m^2 ...)"
    assert rc == 0 and "returned -3" not in err, err
    doc = json.loads((tmp_path / "out" / "identified.json").read_text())
    assert doc["measurement_noise"]["consistent"] is False
