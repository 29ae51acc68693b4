"""``hmgen design`` shows IPOPT's iterations on stderr (iteration and
objective, a few lines a second at most); --quiet silences it; the design
is the same either way."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time

from hmgen.sim.cloop import REPO
from tests.design.test_motion_report_gives_every_objectives_change import small_spec


def _design(spec, out, *extra):
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "hmgen.design.motion", str(spec), "--out", str(out), *extra],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    return r, time.monotonic() - t0


def test_ipopt_iterations_on_stderr_and_quiet_is_silent(tmp_path):
    spec = small_spec(tmp_path)
    r, took = _design(spec, tmp_path / "loud")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert any(re.match(r"design: iteration \d+, objective [-+0-9.e]+", x) for x in lines), r.stderr
    assert re.match(r"design: Solve_Succeeded after \d+ iterations", lines[-1]), lines
    assert len(lines) <= 2 * took + 4, (took, lines)
    q, _ = _design(spec, tmp_path / "quiet", "--quiet")
    assert q.returncode == 0 and q.stderr == "", q.stderr
    loud, quiet = (json.loads((tmp_path / d / "design.json").read_text()) for d in ("loud", "quiet"))
    assert loud["optimised"] == quiet["optimised"] and loud["solver"] == quiet["solver"]
