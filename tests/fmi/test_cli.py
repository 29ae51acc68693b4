"""``hmgen fmu``: writes a valid FMU; refuses bad input with one line on stderr and exit 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("fmpy")
from fmpy.validation import validate_fmu  # noqa: E402

import hmgen  # noqa: E402
from hmgen.fmi.__main__ import main  # noqa: E402


def run(argv, capsys):
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


def test_hmgen_fmu_writes_a_valid_fmu(tmp_path, object_cache):
    out = tmp_path / "out" / "fourbar.fmu"
    r = subprocess.run([sys.executable, "-m", "hmgen", "fmu", "--mechanism", "fourbar", "--params",
                        hmgen.data_path("params/fourbar.toml"), "--fmi", "3", "--kind", "cs", "--out", out,
                        "--cache", object_cache], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and validate_fmu(str(out)) == []


@pytest.mark.parametrize("argv,says", [
    (["--mechanism", "ninebar"], "unknown mechanism 'ninebar'"),
    (["--mechanism", "fourbar", "--controller", "computed_torque", "--kind", "me"], "Co-Simulation only"),
    (["--mechanism", "fourbar", "--controller", "adaptive"], "gain P of the adaptive law has no value"),
    (["--mechanism", "fourbar", "--gain", "Kp"], "expected NAME=V1,V2"),
    (["--mechanism", "fourbar", "--fmi", "4"], "invalid choice: '4'"),
    (["--mechanism", "slidercrank", "--step", "0"], "internal step 0.0 must be positive"),
])
def test_bad_options_are_refused_in_one_line(tmp_path, capsys, argv, says):
    code, err = run([*argv, "--out", tmp_path / "x.fmu"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and says in err, err
    assert not (tmp_path / "x.fmu").exists()


def test_a_negative_mass_in_the_parameter_file_is_refused_by_name(tmp_path, capsys):
    text = hmgen.data_path("params/fourbar.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("n1 = 0.013", "n1 = -0.013"))
    code, err = run(["--mechanism", "fourbar", "--params", bad, "--out", tmp_path / "x.fmu"], capsys)
    assert code == 2 and "n1" in err and err.count("\n") == 1, err


def test_a_start_state_the_loop_cannot_close_on_is_refused(tmp_path, capsys):
    text = hmgen.data_path("params/slidercrank.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(text.replace("ell = 0.2 ", "ell = 0.03"))  # rod shorter than the crank
    code, err = run(["--mechanism", "slidercrank", "--params", short, "--q0", "1.5707963", "--dq0", "0",
                     "--out", tmp_path / "x.fmu"], capsys)
    # (load_params warns, on stderr too, where this geometry cannot close)
    mine = [line for line in err.splitlines() if line.startswith("hmgen fmu:")]
    assert code == 2 and len(mine) == 1 and "start state" in mine[0] and "cannot close" in mine[0], err
