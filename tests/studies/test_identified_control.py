"""Issue 14, item 4: the paper's controllers with a model identified from a
simulated experiment (sim/identified_control.py).  The explanation of the
error that is left is checked against the C loop: the linear error model
driven by Y (theta_hat - theta) must predict the continuous-time run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hmgen.studies import identified_control


@pytest.fixture(scope="module")
def doc(tmp_path_factory):
    out = tmp_path_factory.mktemp("identified_control")
    identified_control.study(out, log=lambda *a, **k: None)
    d = json.loads((out / "summary.json").read_text())
    d["_report"] = (out / "report.md").read_text()
    return d


def test_identified_model_brings_computed_torque_near_the_exact_floor(doc):
    ct = doc["rms_error"]["ct_estimated"]
    table2, ided, exact = (np.asarray(ct[k]) for k in ("table2", "identified", "exact"))
    assert np.all(table2 / ided > 20), (table2, ided)      # 78 / 17 mrad -> below 1 mrad
    assert np.all(ided >= exact), (ided, exact)              # the exact model stays the floor
    assert np.all(ided < 50 * exact), (ided, exact)


def test_estimates_lie_within_three_standard_errors(doc):
    th, th_hat, sd = (np.asarray(doc[k]) for k in ("theta_true", "theta_hat", "theta_std"))
    assert np.all(np.abs(th_hat - th) < 3 * sd), (th_hat - th) / sd


def test_parameter_error_predicts_the_continuous_time_tracking_error(doc):
    """D_hat (dde + Kv de + Kp e) = -Y dtheta, filtered per joint, against
    the simulated continuous-time computed torque with the identified model."""
    pred = np.asarray(doc["predicted_continuous_ct_rms_error"])
    sim = np.asarray(doc["rms_error"]["ct_estimated_continuous"]["identified"])
    np.testing.assert_allclose(pred, sim, rtol=0.05)
    exact = np.asarray(doc["rms_error"]["ct_estimated_continuous"]["exact"])
    assert np.all(sim > 1e3 * exact), "the continuous exact run must be far below: the error is the model's"


def test_report_names_the_largest_contribution(doc):
    parts = np.asarray(doc["model_torque_error_rms_by_parameter"])
    name = doc["theta_names"][int(np.argmax(parts[0]))]
    assert f"The largest share is `{name}` on q1" in doc["_report"]
