"""runtime.progress.Progress: the first call writes, later ones only once
``interval`` has passed on its clock; done() always writes; disabled, it
writes nothing."""

import io

from hmgen.runtime.progress import Progress


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_lines_are_throttled_to_the_interval():
    clock, out = Clock(), io.StringIO()
    pr = Progress("job", interval=0.5, stream=out, clock=clock)
    for k in range(1, 10001):  # 10 000 iterations over 5 s of clock
        clock.t = k * 5e-4
        pr(k, 1.0 / k)
    lines = out.getvalue().splitlines()
    assert 9 <= len(lines) <= 11, lines  # ~ one per 0.5 s, never one per call
    assert lines[0] == "job: iteration 1, objective 1"
    assert all(x.startswith("job: iteration ") and ", objective " in x for x in lines)


def test_done_always_writes_and_quiet_writes_nothing():
    out = io.StringIO()
    pr = Progress("job", stream=out, clock=Clock())
    pr(1, 2.0)
    pr(2, 1.0)  # same instant: throttled
    pr.done("finished")
    assert out.getvalue().splitlines() == ["job: iteration 1, objective 2", "job: finished"]
    quiet = io.StringIO()
    q = Progress("job", enabled=False, stream=quiet, clock=Clock())
    q(1, 2.0)
    q.done("finished")
    assert quiet.getvalue() == ""
