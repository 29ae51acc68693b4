"""The FMU binary under AddressSanitizer and UBSan: simulations and bad input, no report.

The binary is built with the sanitizers (build_fmu(sanitize=True)) and
loaded by FMPy in a child interpreter with the ASan runtime preloaded.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("fmpy")

from hmgen.codegen import cbuild  # noqa: E402
from hmgen.fmi import build_fmu  # noqa: E402

CHILD = textwrap.dedent("""
    import sys, math
    import fmpy
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    path = sys.argv[1]
    # A simulation in each interface.
    fmpy.simulate_fmu(path, fmi_type="CoSimulation", stop_time=0.05, step_size=1e-4, output_interval=1e-3)
    fmpy.simulate_fmu(path, fmi_type="ModelExchange", stop_time=0.05, relative_tolerance=1e-8)
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    def slave():
        s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="asan")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        return s
    refused = 0
    # unassembled start (links that cannot reach), NaN torque, negative mass
    for name, value, when in ((sys.argv[2], 0.01, "init"), ("tau_q1", math.nan, "set"), (sys.argv[3], -1.0, "init")):
        s = slave()
        try:
            if when == "set":
                s.exitInitializationMode()
            s.setReal([vr[name]], [value])
            s.exitInitializationMode()
            s.doStep(0.0, 1e-4)
        except FMICallException:
            refused += 1
        s.freeInstance()
    assert refused == 3, refused
    print("ok")
""")


def asan_runtime() -> str:
    out = subprocess.run([cbuild.cc(), "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    if not os.path.isabs(out):
        pytest.skip("the compiler has no ASan runtime")
    return out


@pytest.mark.slow
def test_fmu_under_asan_and_ubsan_simulates_and_refuses_bad_input_cleanly(tmp_path):
    runtime = asan_runtime()
    path = build_fmu("fivebar", tmp_path / "fivebar_asan.fmu", sanitize=True)
    env = dict(os.environ, LD_PRELOAD=runtime,
               # CPython itself leaks by design; the FMU's own frees are checked by ASan's heap checks.
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    r = subprocess.run([sys.executable, "-c", CHILD, str(path), "L3", "m1"], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
    assert "AddressSanitizer" not in r.stderr and "runtime error" not in r.stderr, r.stderr
