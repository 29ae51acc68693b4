"""A tracking error is shown in mrad for an angle and in mm for a
displacement (a slider), as the meta's coordinate records say (kind and
unit per coordinate): in report.md's tables and the error figures' labels."""

from __future__ import annotations

import copy
import json

import numpy as np

from hmgen.sim import figures, report
from hmgen.sim.run import coordinate_kinds, run
from hmgen.sim.scenario import load_scenario
from tests.sim.scenario_copy import gated, scenario_text


def _short_doc(sim_env, tmp_path):
    sc = tmp_path / "short.toml"
    sc.write_text(scenario_text("paper", horizon="0.05"))
    run(sc, tmp_path / "out", gated(sim_env, "fivebar"), figs=False, log=lambda *a: None, warn=lambda *a: None)
    return sc, json.loads((tmp_path / "out" / "metrics.json").read_text())


def test_kinds_come_from_the_meta_coordinate_records(sim_env, tmp_path):
    sc, _ = _short_doc(sim_env, tmp_path)
    scenario = load_scenario(sc)
    meta = json.loads((gated(sim_env, "fivebar").generated / "fivebar_meta.json").read_text())
    assert coordinate_kinds(meta, scenario) == ["angle", "angle"]
    slider = copy.deepcopy(meta)
    for c in slider["coordinates"]:
        if c["name"] == "q2":
            c["kind"], c["unit"] = "displacement", "m"
    assert coordinate_kinds(slider, scenario) == ["angle", "displacement"]


def test_report_tables_give_a_sliders_error_in_mm(sim_env, tmp_path):
    _, doc = _short_doc(sim_env, tmp_path)
    angles = report.render(doc)
    assert "rms e [mrad]" in angles and "[mm]" not in angles
    mixed = copy.deepcopy(doc)
    mixed["mechanism"]["q_kinds"] = ["angle", "displacement"]
    text = report.render(mixed)
    assert "rms e [mrad / mm]" in text and "rms e [mrad]" not in text
    sliders = copy.deepcopy(doc)
    sliders["mechanism"]["q_kinds"] = ["displacement", "displacement"]
    text = report.render(sliders)
    assert "rms e [mm]" in text and "mrad" not in text.split("| case | name |")[1].split("\n")[0]


class _Run:
    def __init__(self, n=50):
        self.t = np.linspace(0, 1, n)
        self.error = np.column_stack([1e-3 * np.sin(self.t), 2e-4 * np.cos(self.t)])
        self.q = self.error
        self.complete = True


class _Case:
    label, model, control = "c", "m", "sampled"


def test_error_figure_labels_a_sliders_error_in_mm(tmp_path, monkeypatch):
    titles = {}
    real = figures._save

    def keep(fig, path, tight=False):
        titles[path.name] = [ax.get_title() for ax in fig.axes]
        real(fig, path, tight)

    monkeypatch.setattr(figures, "_save", keep)
    figures.tracking_errors(tmp_path / "e.png", [(_Case(), _Run())], "computed_torque", ["angle", "displacement"])
    got = titles["e.png"]
    assert "$e_{1}$ [mrad]" in got and "$e_{2}$ [mm]" in got
