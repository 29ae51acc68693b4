"""A progress line on stderr for long steps (optimisers, long runs).

``Progress(label)`` is called once per iteration with the iteration number
and the objective; it writes ``<label>: <unit> <k>, objective <f>`` at
most every ``interval`` seconds (the first call and :meth:`done` always
write), so a fast loop costs a clock read per call and prints a few lines a
second at most.  ``enabled=False`` (the tools' ``--quiet``) writes nothing.
It only observes: nothing it does changes what the loop computes.
"""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, *, enabled: bool = True, interval: float = 0.5, stream=None,
                 clock=time.monotonic, unit: str = "iteration"):
        self.label, self.enabled, self.interval, self.unit = label, bool(enabled), float(interval), unit
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.last: float | None = None
        self.lines = 0

    def __call__(self, iteration: int, objective: float, extra: str = "") -> None:
        if not self.enabled:
            return
        now = self.clock()
        if self.last is not None and now - self.last < self.interval:
            return
        self.last = now
        self._write(f"{self.label}: {self.unit} {iteration}, objective {objective:.6g}" + (f", {extra}" if extra else ""))

    def done(self, text: str) -> None:
        if self.enabled:
            self._write(f"{self.label}: {text}")

    def _write(self, line: str) -> None:
        self.lines += 1
        print(line, file=self.stream, flush=True)
