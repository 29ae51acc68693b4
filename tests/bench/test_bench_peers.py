"""The peers' models are built from the contract, and the pieces the
benchmark relies on do what they claim.

Fast checks only: no timing is asserted anywhere (the machine is shared;
the benchmark reports same-process ratios, never absolute limits).  The
Pinocchio and MuJoCo checks that need the optional wheels skip without them.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hmgen.bench import extras
from hmgen.bench.pinocchio_fivebar import Tree
from hmgen.codegen import cbuild
from hmgen.verify import parameters as VP

META = json.loads(cbuild.paths().meta.read_text(encoding="utf-8"))


def _p():
    from pathlib import Path

    return np.asarray(VP.load(Path(__file__).resolve().parents[2] / "params" / "table1.toml", META), float)


def _value(name):
    names = [q["name"] for q in META["parameters"]]
    return float(_p()[names.index(name)])


def test_pinocchio_tree_is_depth_first_from_the_description():
    tree = Tree(META, _p())
    # Every body comes after its parent, and a chain is finished before the next starts.
    assert tree.order == ["link1", "link3", "link2", "link4"]
    assert tree.parent == [-1, 0, -1, 2]
    described = Tree(META, _p(), order="described")
    assert described.order == [b["name"] for b in META["mechanism"]["bodies"]]
    assert described.parent == [-1, -1, 0, 1]


def test_pinocchio_tree_geometry_is_the_parameter_file():
    tree = Tree(META, _p())
    # link3 hangs at P1 = (L1, 0) of link1; link2 at the ground point O2 = (L5, 0).
    assert tree.joint[tree.order.index("link3")] == (_value("L1"), 0.0)
    assert tree.joint[tree.order.index("link2")] == (_value("L5"), 0.0)
    # the loop joins the tips of links 3 and 4
    (a, ax, _), (b, bx, _) = tree.loop
    assert (tree.order[a], ax) == ("link3", _value("L3"))
    assert (tree.order[b], bx) == ("link4", _value("L4"))
    assert tree.gravity == (0.0, -_value("g"))
    assert tree.mass == [_value(f"m{k}") for k in (1, 3, 2, 4)]


def test_relative_joint_angles_undo_the_absolute_ones():
    tree = Tree(META, _p())
    q_abs = np.array([0.3, -0.2, 1.1, 2.4])  # q1 q2 q3 q4 in meta.json's coordinate order
    rel = tree.relative(q_abs)
    # summing relative angles down each chain gives back the absolute ones
    absolute = np.zeros(4)
    for i, par in enumerate(tree.parent):
        absolute[i] = rel[i] + (absolute[par] if par >= 0 else 0.0)
    assert np.allclose(absolute, q_abs[tree.col], rtol=0, atol=1e-15)


def test_tree_refuses_an_expression_it_cannot_evaluate():
    meta = json.loads(json.dumps(META))
    meta["mechanism"]["bodies"][0]["com"]["along"] = "Lc1/2"
    with pytest.raises(ValueError, match="Lc1/2"):
        Tree(meta, _p())


def test_extras_reports_only_missing_or_wrong_pins():
    from importlib import metadata

    np_version = metadata.version("numpy")
    assert extras.missing([f"numpy=={np_version}"]) == []
    assert extras.missing(["numpy==0.0.1"]) == ["numpy==0.0.1"]
    assert extras.missing(["no-such-package-hmgen==1.0"]) == ["no-such-package-hmgen==1.0"]


def test_extras_skips_an_undefined_extra(capsys):
    assert extras.main(["no_such_extra"]) == 0
    assert "no [no_such_extra] extra" in capsys.readouterr().err


def test_mujoco_defaults_model_leaves_solver_settings_to_mujoco():
    mujoco = pytest.importorskip("mujoco")
    from hmgen.bench.mujoco_fivebar import mjcf

    m = mujoco.MjModel.from_xml_string(mjcf(_p(), timestep=None, integrator=None, settings="defaults"))
    # MuJoCo's own defaults, read from an empty model rather than typed in
    ref = mujoco.MjModel.from_xml_string("<mujoco/>")
    for field in ("timestep", "tolerance", "iterations", "ls_iterations", "integrator", "solver", "cone"):
        assert getattr(m.opt, field) == getattr(ref.opt, field), field
    assert m.opt.disableflags == ref.opt.disableflags
    stiff = mujoco.MjModel.from_xml_string(mjcf(_p(), settings="stiff"))
    assert stiff.opt.tolerance < m.opt.tolerance and stiff.eq_solimp[0][0] > m.eq_solimp[0][0]


def test_mjcf_rejects_an_unknown_setting():
    from hmgen.bench.mujoco_fivebar import mjcf

    with pytest.raises(ValueError, match="settings"):
        mjcf(_p(), settings="fast")


def test_same_process_ratio_is_the_median_of_per_repeat_ratios():
    from hmgen.bench.baselines import same_process_ratios

    raw = {"ours_inverse": [1.0, 2.0, 4.0], "ours_forward": [1.0, 1.0, 1.0],
           "ours_model_inverse": [2.0, 2.0, 2.0], "ours_model_forward": [1.0, 2.0, 1.0]}
    r = same_process_ratios([10.0, 10.0, 10.0], [3.0, 5.0, 4.0], raw)
    assert r["inverse"] == 5.0 and r["forward"] == 4.0
    assert r["model_inverse"] == 5.0 and r["model_forward"] == 3.0
    assert all(math.isfinite(v) for v in r.values())
