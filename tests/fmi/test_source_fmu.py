"""The FMU's sources alone build a working binary (FMPy's CMake build of a source FMU)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.build import build_platform_binary  # noqa: E402


def trajectory(path_or_dir):
    res = fmpy.simulate_fmu(str(path_or_dir), fmi_type="CoSimulation", stop_time=0.2, step_size=1e-3,
                            output_interval=1e-3, start_values={"tau_u1": 0.01}, output=["u1", "xs"])
    return np.stack([res["u1"], res["xs"]], axis=1)


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_sources_build_a_binary_that_gives_the_shipped_binary_s_trajectory(fmu, tmp_path, version):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    path = fmu("slidercrank", fmi_version=version)
    shipped = trajectory(path)
    unzipped = tmp_path / "fmu"
    fmpy.extract(str(path), str(unzipped))
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, tmp_path / "build")
    rebuilt = trajectory(unzipped)
    assert np.max(np.abs(rebuilt - shipped)) <= 1e-12
