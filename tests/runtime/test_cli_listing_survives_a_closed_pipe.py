"""`hmgen scenarios | head -1` (or `| grep -q`) closes the pipe early; the CLI
must end quietly then, as `ls` does. CI's package check once failed on the
traceback this printed."""
from __future__ import annotations

import subprocess
import sys

from hmgen.sim.cloop import REPO


def test_scenarios_listing_ends_quietly_when_the_reader_closes_the_pipe():
    cli = subprocess.Popen([sys.executable, "-m", "hmgen.cli", "scenarios"], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    cli.stdout.close()   # the reader is gone before the first line: every write fails
    err = cli.stderr.read().decode()
    rc = cli.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert rc == 0, (rc, err)
