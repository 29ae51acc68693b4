"""HM vs direct drive (sim/hybrid_vs_direct.py): the metrics on closed-form
signals, the drives' kinematics against finite differences, and the work
balance that ties the three drives together."""

import math

import numpy as np
import pytest

from hmgen.studies import hybrid_vs_direct as hvd

SMALL = hvd.Setup(samples=360)


@pytest.fixture(scope="module")
def drives():
    return hvd.drives(SMALL)


def test_metrics_of_a_sine_torque_at_unit_speed_match_closed_form():
    t = np.linspace(0.0, 2 * math.pi, 4000, endpoint=False)
    m = hvd.motor_metrics(t, 3.0 * np.sin(t), np.full_like(t, 2.0))
    assert m["peak_torque"] == pytest.approx(3.0, rel=1e-6)
    assert m["rms_torque"] == pytest.approx(3.0 / math.sqrt(2), rel=1e-9)
    assert m["peak_power"] == pytest.approx(6.0, rel=1e-6)
    assert m["energy"] == pytest.approx(6.0 * 4.0, rel=1e-6)   # int_0^2pi |sin| = 4
    assert m["net_energy"] == pytest.approx(0.0, abs=1e-9)


def test_direct_drive_ram_follows_the_hm_ram(drives):
    hm, dd, _ = drives
    assert np.max(np.abs(dd.y - hm.y)) < 1e-10
    assert np.all(dd.q[:, 1] == SMALL.lock)


def _rate(x, h):
    """Fourth-order central difference of a periodic sample."""
    return (-np.roll(x, -2) + 8 * np.roll(x, -1) - 8 * np.roll(x, 1) + np.roll(x, 2)) / (12 * h)


@pytest.mark.parametrize("which", ["hm", "direct"])
def test_joint_rates_and_accelerations_equal_finite_differences(drives, which):
    hm, dd, _ = drives
    d = hm if which == "hm" else dd
    h = d.t[1] - d.t[0]
    for j in range(2):
        q = d.q[:, j] - (hm.dq[0, 0] * d.t if (which == "hm" and j == 0) else 0.0)
        dq = d.dq[:, j] - (hm.dq[0, 0] if (which == "hm" and j == 0) else 0.0)
        fd, fdd = _rate(q, h), _rate(d.dq[:, j], h)
        scale = max(1.0, np.max(np.abs(dq)))
        assert np.max(np.abs(fd - dq)) < 1e-4 * scale
        assert np.max(np.abs(fdd - d.ddq[:, j])) < 1e-4 * max(1.0, np.max(np.abs(d.ddq[:, j])))


def test_net_motor_work_per_cycle_is_the_work_done_on_the_load(drives):
    # over a periodic cycle the linkage's energy returns to its start, so
    # the motors' net work is the work done against the process load,
    # -int F v_ram dt, whichever motors supply it
    hm, dd, law = drives
    lib = hvd.library("sevenbar")
    _, p = hvd._params(SMALL, None)
    theta = hm.dq[0, 0] * hm.t
    v = np.array([lib.output_kinematics(p, law.mode, q, dq, np.zeros(2))[1][1] for q, dq in zip(hm.q, hm.dq)])
    h = hm.t[1] - hm.t[0]
    load_work = -np.sum(law.load(theta) * v) * h
    assert abs(load_work) > 0.5   # the load does matter here
    assert np.sum(hm.power) * h == pytest.approx(load_work, rel=1e-6)
    assert np.sum(dd.power[:, 0]) * h == pytest.approx(load_work, rel=1e-6)


def test_both_servo_total_is_the_sum_of_the_hm_joints(drives):
    hm, dd, _ = drives
    rows = hvd.comparison(hm, dd)
    a, b = rows["(ii) both servo: joint 1"], rows["(ii) both servo: joint 2"]
    assert rows["(ii) both servo: total"]["energy"] == pytest.approx(a["energy"] + b["energy"])
    assert rows["(i) HM servo (joint 2)"] == b


def test_stiffer_cv_motor_converges_to_the_ideal_constant_speed_drive():
    # the slip model's deviation from ideal speed regulation falls like 1/k
    ideal = hvd.drives(hvd.Setup(samples=180))[0].tau[:, 0]
    dev, ripple = [], []
    for k in (20.0, 50.0):
        run = hvd.slip_run(hvd.Setup(flywheel=0.2), stiffness=k, cycles=2, steps=180)
        dev.append(np.max(np.abs(run.tau[:, 0] - ideal)) / np.max(np.abs(ideal)))
        ripple.append(run.speed_ripple)
    assert dev[1] < 0.5 * dev[0] and ripple[1] < 0.5 * ripple[0]
    assert dev[1] < 0.1 and ripple[1] < 0.02


def test_soft_cv_motor_ripple_falls_with_flywheel():
    small = hvd.slip_run(hvd.Setup(flywheel=0.0), stiffness=1.0, cycles=2, steps=120)
    big = hvd.slip_run(hvd.Setup(flywheel=1.0), stiffness=1.0, cycles=2, steps=120)
    assert big.speed_ripple < 0.5 * small.speed_ripple


def test_cli_rejects_bad_speed_with_exit_2(tmp_path, capsys):
    assert hvd.main(["--out", str(tmp_path), "--omega", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--omega" in err[0]


def test_cli_rejects_missing_scenario_with_exit_2(tmp_path, capsys):
    assert hvd.main(["--out", str(tmp_path), "--scenario", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml" in capsys.readouterr().err


def test_direct_drive_through_a_dead_centre_is_refused():
    # a locked servo crank at 0 rad makes the ram's top lie above the
    # linkage's reach on one branch: the crank would have to pass a dead centre
    with pytest.raises(hvd.DriveError, match="dead centre"):
        hvd.drives(hvd.Setup(samples=90, lock=0.0))


@pytest.mark.slow
def test_report_is_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        d.mkdir()
        hvd.main(["--out", str(d), "--samples", "180"])
    assert (a / "hybrid_vs_direct.md").read_bytes() == (b / "hybrid_vs_direct.md").read_bytes()
    for f in ("fig1_servo_torque.png", "fig1_servo_power.png", "sweep_speed.png", "sweep_flywheel.png"):
        assert (a / f).read_bytes() == (b / f).read_bytes()


# The page compares two unoptimised machines; docs/hm_design.md is the fair
# comparison, and the page's note quotes it from that page, not from a copy.
_PAGE = """# Co-design

## sevenbar: `sevenbar_press.toml`

| | HM servo, model | HM servo, C loop | optimised direct drive | ratio, model | ratio, C loop | target |
|---|---:|---:|---:|---:|---:|---:|
| peak torque [N m] | 0.07 | 0.25 | 2.5 | 0.03 | 0.1 | <= 0.25 |
| energy per cycle int abs(P) dt [J] | 0.2 | 0.4 | 4.0 | 0.05 | 0.1 | <= 0.15 |

## fivebar: `fivebar_press.toml`
"""


def test_note_quotes_the_co_design_pages_c_loop_columns(tmp_path):
    page = tmp_path / "hm_design.md"
    page.write_text(_PAGE, encoding="utf-8")
    assert hvd.fair_comparison(page) == {"peak": (0.25, 2.5, 0.1), "energy": (0.4, 4.0, 0.1)}
    note = hvd.superseding_note(1.59, 0.28, page)
    assert "Neither machine on this page\n> is optimised" in note and "docs/hm_design.md" in note
    assert "0.100 x the optimised direct drive's peak torque\n> (0.25 against 2.5 N m)" in note
    assert "0.100 x its energy per cycle (0.4 against\n> 4 J)" in note and "1.59 x peak torque" in note


@pytest.mark.parametrize("cut,what", [("## sevenbar", "no '## sevenbar' section"),
                                      ("ratio, C loop", "no table with a 'ratio, C loop' column"),
                                      ("| energy per cycle", "no 'energy per cycle' row"),
                                      ("| 0.25 | 2.5 |", "not three numbers")])
def test_a_page_without_the_comparison_is_refused_naming_it(tmp_path, cut, what):
    page = tmp_path / "hm_design.md"
    page.write_text(_PAGE.replace(cut, "| x | y |" if cut.startswith("| 0.25") else "other"), encoding="utf-8")
    with pytest.raises(hvd.SetupError, match=f"hm_design.md: .*{what}"):
        hvd.fair_comparison(page)


def test_committed_page_opens_with_the_note_of_the_committed_co_design():
    doc = (hvd.REPO / "docs/hybrid_vs_direct.md").read_text(encoding="utf-8")
    fair = hvd.fair_comparison()
    head = "\n".join(doc.splitlines()[:14])
    assert "> **Superseded for design questions by `docs/hm_design.md`.**" in head
    (hp, dp, rp), (he, de, re_) = fair["peak"], fair["energy"]
    flat = " ".join(head.replace("> ", "").split())
    assert f"{rp:.3f} x the optimised direct drive's peak torque ({hp:.4g} against {dp:.4g} N m)" in flat
    assert f"{re_:.3f} x its energy per cycle ({he:.4g} against {de:.4g} J)" in flat
