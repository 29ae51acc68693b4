"""The notebook example in sim/README.md runs as written (on a verified build)."""

from __future__ import annotations

import re

from hmgen.sim.cloop import REPO

README = REPO / "sim" / "README.md"


def _example() -> str:
    text = README.read_text(encoding="utf-8")
    m = re.search(r"<!-- notebook-example[^>]*-->\s*```python\n(.*?)```", text, re.S)
    assert m, "sim/README.md lost its notebook example"
    return m.group(1)


def test_readme_notebook_example_runs(env, monkeypatch, capsys):
    code = _example()
    line = "paths = Paths()"
    assert line in code
    # The example uses what `make sim` built; the test points it at the session's verified build.
    code = code.replace(line, "paths = __paths__", 1)
    monkeypatch.chdir(REPO)
    ns = {"__paths__": env.paths}
    exec(compile(code, str(README), "exec"), ns)
    out = capsys.readouterr().out
    assert "CT + SMC sgn(s)" in out
    assert ns["m"]["complete"] and len(ns["m"]["rms_error"]) == ns["scenario"].nq
