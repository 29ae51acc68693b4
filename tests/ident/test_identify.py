"""Identification of base parameters and friction from simulated measurements.

The truth is a five-bar that is neither Table 1 nor Table 2 (Table 1's
lengths, other masses, offsets and inertias), with viscous and smooth
Coulomb friction on both cranks, a 16-bit encoder and torque noise.  The
true base parameters are written out here from the paper's grouping, not
taken from the library or the code under test.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from hmgen.ident import identify
from hmgen.runtime.batch import Batch
from hmgen.runtime.binding import library
from hmgen.ident.identification import data, estimate, experiment as ex, filtering, pipeline
from hmgen.runtime.params import load_params
from tests.conftest import PARAMS

TRUE = dict(L1=0.08, L2=0.1, L3=0.25, L4=0.25, L5=0.25, Lc1=0.01, Lc2=0.03, Lc3=0.11, Lc4=0.14,
            m1=1.1, m2=0.35, m3=0.45, m4=0.3, I1=0.001, I2=0.0008, I3=0.0035, I4=0.0045, g=9.81)
VISCOUS, COULOMB = np.array([0.02, 0.03]), np.array([0.05, 0.08])  # N m s/rad, N m
SIGMA = np.array([0.02, 0.03])  # N m
DT, DURATION = 1e-3, 20.0


def fivebar_theta(v: dict) -> np.ndarray:
    """Base parameters of the five-bar by hand: each crank carries its coupler's mass at its tip,
    and link 4's first moment is shared between the two cranks' tips through the loop."""
    L1, L2, L3, L4 = v["L1"], v["L2"], v["L3"], v["L4"]
    h4 = v["m4"] * v["Lc4"]
    J = {i: v[f"I{i}"] + v[f"m{i}"] * v[f"Lc{i}"] ** 2 for i in (1, 2, 3, 4)}
    return np.array([J[1] + L1 ** 2 * (v["m3"] + h4 / L4), v["m1"] * v["Lc1"] + L1 * (v["m3"] + h4 / L4),
                     J[2] + L2 ** 2 * (v["m4"] - h4 / L4), v["m2"] * v["Lc2"] + L2 * (v["m4"] - h4 / L4),
                     J[3] + L3 ** 2 * h4 / L4, v["m3"] * v["Lc3"] + L3 * h4 / L4, J[4] - L4 * h4])


@pytest.fixture(scope="module")
def lib():
    return library("fivebar")


@pytest.fixture(scope="module")
def batch():
    return Batch()


def p_of(lib, values):
    return np.array([values[n] for n in lib.param_names])


def simulate(lib, batch, seed, values=TRUE, trajectory=None, sigma=SIGMA, duration=DURATION):
    fr = ex.Friction(viscous=VISCOUS, coulomb=COULOMB)
    t, qm, taum, _, _ = ex.simulate(batch, p_of(lib, values), 1, trajectory or ex.default_excitation(), duration,
                                    DT, fr, ex.Sensors(2 ** 16, sigma), seed)
    return t, qm, taum


def identify_arrays(lib, t, q, tau, prior):
    meas = data.Measurements(t=t, q=q, tau=tau, dt=float(t[1] - t[0]), q_names=lib.q_names,
                             tau_names=("tau1", "tau2"), path="<memory>")
    return pipeline.identify(lib, meas, prior)


def truth_vector():
    return np.concatenate([fivebar_theta(TRUE), VISCOUS, COULOMB])


def test_hand_grouping_matches_library_base_parameters(lib):
    # Guards the test's own truth: if this fails the other tests compare with a wrong theta.
    assert np.allclose(lib.base_parameters(p_of(lib, TRUE)), fivebar_theta(TRUE), rtol=1e-13, atol=0)


def test_every_estimate_lies_within_three_standard_errors_of_the_truth(lib, batch):
    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    ident = identify_arrays(lib, *simulate(lib, batch, seed=11), prior)
    z = (ident.estimate.value - truth_vector()) / ident.estimate.std
    assert np.all(np.abs(z) < 3.0), dict(zip(ident.estimate.names, np.round(z, 2)))


def test_standard_errors_match_the_spread_over_noise_seeds(lib, batch):
    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    zs = []
    for seed in range(8):
        e = identify_arrays(lib, *simulate(lib, batch, seed=100 + seed), prior).estimate
        zs.append((e.value - truth_vector()) / e.std)
    zs = np.array(zs)
    # 8 x 11 z-scores: if the standard errors are right their spread is 1
    # (a chi-square with 88 degrees of freedom puts it in [0.85, 1.15] at
    # about 95 %); too small errors give a spread well above, too large below.
    spread = float(np.sqrt(np.mean(zs ** 2)))
    assert 0.75 < spread < 1.3, spread
    assert abs(float(np.mean(zs))) < 0.4


@pytest.mark.slow
def test_standard_errors_per_parameter_over_forty_seeds(lib, batch):
    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    zs = []
    for seed in range(40):
        e = identify_arrays(lib, *simulate(lib, batch, seed=1000 + seed), prior).estimate
        zs.append((e.value - truth_vector()) / e.std)
    zs = np.array(zs)
    per = np.sqrt(np.mean(zs ** 2, axis=0))
    assert np.all((per > 0.65) & (per < 1.4)), per
    assert np.all(np.abs(np.mean(zs, axis=0)) < 3.0 / np.sqrt(40) * 1.5), np.mean(zs, axis=0)


def test_noise_level_is_recovered_from_the_residuals(lib, batch):
    # The filter passes a fraction 2 f_c / f_s of white noise power (ideal low
    # pass); the estimate must see the torque noise through the same factor.
    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    ident = identify_arrays(lib, *simulate(lib, batch, seed=5), prior)
    fc, fs = ident.filtered.cutoff_hz, ident.filtered.fs
    expected = SIGMA * np.sqrt(2 * fc / fs)
    assert np.allclose(ident.estimate.noise_sigma, expected, rtol=0.3)


def test_cutoff_from_data_sits_above_the_highest_harmonic_and_below_nyquist():
    fs, f_top = 1000.0, 3.0
    t = np.arange(20000) / fs
    q = np.column_stack([np.sin(2 * np.pi * 0.5 * t) + 0.1 * np.sin(2 * np.pi * f_top * t), 0.3 * t])
    fc = filtering.choose_cutoff(q, fs)
    assert f_top * 2 < fc < fs / 2


def test_realisation_reproduces_theta_hat_and_loads_as_a_parameter_file(lib, batch, tmp_path):
    t, q, tau = simulate(lib, batch, seed=3)
    data.write_csv(tmp_path / "exp.csv", t, q, tau, lib.q_names)
    rc = identify.main(["--data", str(tmp_path / "exp.csv"), "--geometry", str(PARAMS / "table1.toml"),
                        "--out", str(tmp_path / "out")])
    assert rc == 0
    doc = json.loads((tmp_path / "out" / "identified.json").read_text())
    for key in ("theta", "theta_std", "theta_names", "friction", "condition_number", "residual_rms",
                "samples_used", "filter"):
        assert key in doc
    p = load_params(tmp_path / "out" / "identified.toml", check_geometry=False)
    theta = np.array(doc["theta"])
    assert np.max(np.abs(fivebar_theta(dict(zip(lib.param_names, p))) / theta - 1)) < 1e-12
    # Lengths and g come from the geometry file untouched.
    geometry = tomllib.loads((PARAMS / "table1.toml").read_text())
    for k in ("L1", "L2", "L3", "L4", "L5", "g"):
        assert p[lib.param_names.index(k)] == geometry[k]
    assert (tmp_path / "out" / "torque_fit.png").exists() and (tmp_path / "out" / "report.md").exists()


def test_realisation_of_the_prior_theta_is_the_prior_itself(lib):
    from hmgen.ident.identification.realise import Realiser

    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    p = Realiser(lib, prior).realise(fivebar_theta(dict(zip(lib.param_names, prior))))
    assert np.allclose(p, prior, rtol=1e-12, atol=1e-15)


def test_impossible_theta_names_the_implausible_base_parameter(lib):
    from hmgen.ident.identification.realise import Realiser, RealisationError

    prior = load_params(PARAMS / "table1.toml", check_geometry=False)
    theta = fivebar_theta(dict(zip(lib.param_names, prior)))
    # J3 = I3 + m3 Lc3^2 + L3^2 h4/L4 >= (m3 Lc3)^2/m3 ... a negative J3 needs a negative inertia
    # somewhere, while every other base parameter is realisable.
    theta[4] = -0.01
    with pytest.raises(RealisationError) as info:
        Realiser(lib, prior).realise(theta)
    assert "J3_grouped" in info.value.implausible
    assert "J3_grouped" in str(info.value)


def test_validation_error_is_at_the_noise_level(lib, batch, tmp_path):
    for seed, name in ((21, "a.csv"), (22, "b.csv")):
        t, q, tau = simulate(lib, batch, seed, duration=12.0)
        data.write_csv(tmp_path / name, t, q, tau, lib.q_names)
    rc = identify.main(["--data", str(tmp_path / "a.csv"), "--validate", str(tmp_path / "b.csv"), "--geometry",
                        str(PARAMS / "table1.toml"), "--out", str(tmp_path / "out")])
    assert rc == 0
    v = json.loads((tmp_path / "out" / "identified.json").read_text())["validation"]
    assert all(0.7 < r < 1.4 for r in v["ratio_to_noise"]), v


# ---------------------------------------------------------------- bad data


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")
    return path


def _good_rows(n=400):
    t = np.arange(n) * 1e-3
    return [[t[k], 0.1 * np.sin(t[k]), 0.2 * np.cos(t[k]), 0.01, 0.02] for k in range(n)]


HEADER = ["t", "q1", "q2", "tau1", "tau2"]


def test_nan_cell_is_named_by_row_and_column(tmp_path):
    rows = _good_rows()
    rows[57][3] = "nan"
    with pytest.raises(data.DataError, match=r"row 59, column tau1: non-finite"):
        data.read_csv(_write(tmp_path / "x.csv", HEADER, rows), ("q1", "q2"))


def test_decreasing_time_is_named_by_row(tmp_path):
    rows = _good_rows()
    rows[100][0] = rows[98][0]
    with pytest.raises(data.DataError, match=r"row 102: t = .* does not increase"):
        data.read_csv(_write(tmp_path / "x.csv", HEADER, rows), ("q1", "q2"))


def test_non_uniform_sampling_is_named_by_row(tmp_path):
    rows = _good_rows()
    for r in rows[200:]:
        r[0] += 0.0005
    with pytest.raises(data.DataError, match=r"row 202: sampling not uniform"):
        data.read_csv(_write(tmp_path / "x.csv", HEADER, rows), ("q1", "q2"))


def test_too_few_samples_and_missing_column_are_refused(tmp_path):
    with pytest.raises(data.DataError, match=r"50 samples, at least"):
        data.read_csv(_write(tmp_path / "x.csv", HEADER, _good_rows(50)), ("q1", "q2"))
    with pytest.raises(data.DataError, match=r"missing column\(s\) tau2"):
        data.read_csv(_write(tmp_path / "y.csv", HEADER[:-1], [r[:-1] for r in _good_rows()]), ("q1", "q2"))


def test_extra_columns_are_ignored_with_a_note(tmp_path):
    rows = [r + [7] for r in _good_rows()]
    meas = data.read_csv(_write(tmp_path / "x.csv", HEADER + ["current1"], rows), ("q1", "q2"))
    assert any("current1" in n for n in meas.notes)


def test_samples_where_the_loop_cannot_close_are_named_by_row(lib, batch, tmp_path):
    t, q, tau = simulate(lib, batch, seed=1, duration=4.0)
    data.write_csv(tmp_path / "exp.csv", t, q, tau, lib.q_names)
    geometry = (PARAMS / "table1.toml").read_text().replace("L5 = 0.25", "L5 = 0.55")
    (tmp_path / "far.toml").write_text(geometry)
    with pytest.raises(estimate.LoopError, match=r"^row \d+: q = .*the loop cannot close"):
        identify.run(identify.parser().parse_args(["--data", str(tmp_path / "exp.csv"), "--geometry",
                                                   str(tmp_path / "far.toml"), "--out", str(tmp_path / "o")]))


def test_unexcited_joint_gives_the_rank_and_the_combinations_and_no_numbers(lib, batch, tmp_path, capsys):
    # Crank 1 held still: its inertia, its viscous and its Coulomb terms cannot be told apart.
    still = ex.Fourier(omega=2 * np.pi / 4, offset=np.array([0.4, 0.0]), rate=np.array([0.0, 0.0]),
                       a=np.array([[0.0, 0.0, 0.0], [0.8, 0.4, 0.2]]), b=np.array([[0.0, 0.0, 0.0], [-0.3, 0.2, -0.1]]))
    t, q, tau = simulate(lib, batch, seed=2, trajectory=still, duration=8.0)
    data.write_csv(tmp_path / "still.csv", t, q, tau, lib.q_names)
    rc = identify.main(["--data", str(tmp_path / "still.csv"), "--geometry", str(PARAMS / "table1.toml"),
                        "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "rank" in err and "fv_q1" in err and "J1_grouped" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "identified.json").exists()


def test_cli_usage_error_exits_2_with_one_line(capsys):
    assert identify.main(["--data", "x.csv"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
