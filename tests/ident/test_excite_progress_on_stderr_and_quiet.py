"""``hmgen excite`` shows its optimiser's progress on stderr (evaluation and
objective, a few lines a second at most), --quiet silences it, and the
fragment it writes is the same either way."""

from __future__ import annotations

import re
import subprocess
import sys
import time

from hmgen.sim.cloop import REPO
from tests.scenario_text import PARAMS

ARGS = ["--params", str(PARAMS / "table1.toml"), "--harmonics", "2", "--offset", "0.39,0", "--rate", "1.5,0",
        "--vmax", "6", "--amax", "60", "--margin", "0.3", "--maxiter", "400", "--restarts", "2"]


def _excite(out, *extra):
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "hmgen.ident.excite", *ARGS, "--out", str(out), *extra],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    return r, time.monotonic() - t0


def test_progress_lines_then_quiet_gives_none_and_the_same_fragment(tmp_path):
    r, took = _excite(tmp_path / "loud.toml")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    steps = [x for x in lines if re.match(r"excite: evaluation \d+, objective [-+0-9.e]+", x)]
    assert steps, r.stderr
    assert lines[-1].startswith("excite: best objective")
    assert len(lines) <= 2 * took + 4, (took, lines)  # at most a few a second
    q, _ = _excite(tmp_path / "quiet.toml", "--quiet")
    assert q.returncode == 0 and q.stderr == "", q.stderr
    # the same fragment; its first comment line echoes the command line, which differs
    loud, quiet = ((tmp_path / f).read_text().splitlines() for f in ("loud.toml", "quiet.toml"))
    assert len(loud) == len(quiet) and loud[1:] == quiet[1:]
    assert [x for x in loud if not x.startswith("#")] == [x for x in quiet if not x.startswith("#")]
