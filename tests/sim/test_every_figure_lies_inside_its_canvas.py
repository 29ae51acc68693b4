"""Every figure ``hmgen sim run`` writes, for each mechanism's packaged
scenario (short horizons), keeps every artist - axes with their labels,
ticks and insets, legends, titles, texts - inside the canvas it is saved on:
no legend runs over the axes' edge or off the image.  Checked with
matplotlib's ``get_tightbbox(renderer)`` against ``fig.bbox`` just before
each save."""

from __future__ import annotations

import pytest

from hmgen.sim import figures
from hmgen.sim.run import run
from tests.sim.scenario_copy import SCENARIO_OF, gated, scenario_text

TOL = 1.0  # px


def _outside(fig) -> list[str]:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    bad = []
    artists = list(fig.axes) + list(fig.legends) + list(fig.texts)  # texts hold the suptitle
    for a in artists:
        if not a.get_visible():
            continue
        bb = a.get_tightbbox(renderer)
        if bb is None:
            continue
        if bb.x0 < box.x0 - TOL or bb.y0 < box.y0 - TOL or bb.x1 > box.x1 + TOL or bb.y1 > box.y1 + TOL:
            what = type(a).__name__
            if hasattr(a, "get_text"):
                what += f" {a.get_text()[:40]!r}"
            elif hasattr(a, "get_ylabel"):
                what += f" {a.get_ylabel()[:40]!r}"
            bad.append(f"{what}: {tuple(round(v) for v in bb.extents)} outside {tuple(round(v) for v in box.extents)}")
    return bad


@pytest.mark.parametrize("mechanism", sorted(SCENARIO_OF))
def test_every_artist_of_every_figure_is_inside_the_canvas(sim_env, tmp_path, monkeypatch, mechanism):
    paths = gated(sim_env, mechanism)
    horizon = "0.3" if mechanism == "fivebar" else "0.5"
    sc = tmp_path / "short.toml"
    sc.write_text(scenario_text(SCENARIO_OF[mechanism], horizon=horizon))
    checked, problems = [], {}
    save = figures._save

    def checking_save(fig, path, tight=False):
        checked.append(path.name)
        if not tight:  # a tight save grows the canvas to what it holds
            bad = _outside(fig)
            if bad:
                problems[path.name] = bad
        save(fig, path, tight)

    monkeypatch.setattr(figures, "_save", checking_save)
    out = tmp_path / "out"
    run(sc, out, paths, log=lambda *a: None, warn=lambda *a: None)
    written = sorted(p.name for p in out.glob("*.png"))
    assert written and sorted(checked) == written
    assert not problems, "\n".join(f"{k}: {v}" for k, vs in problems.items() for v in vs)
