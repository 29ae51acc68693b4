"""The continuity MuJoCo is a coherent set: mujoco 4 imports its companion
wheels of the same version and refuses to start otherwise (the first try
pinned mujoco alone and its child failed), and it is older than the [bench]
pin, or there would be nothing to continue."""

from __future__ import annotations

import tomllib

from hmgen.bench import mujoco_continuity as mc


def _version(pin: str) -> tuple[int, ...]:
    return tuple(int(x) for x in pin.partition("==")[2].split("."))


def test_continuity_pins_are_one_mujoco_version_older_than_the_bench_pin():
    pins = mc.pins()
    assert pins and pins[0].startswith("mujoco=="), pins
    assert {_version(p) for p in pins} == {_version(pins[0])}, pins
    assert {p.partition("==")[0] for p in pins} >= {"mujoco", "mujoco-core"}, pins
    bench = tomllib.loads(mc.PYPROJECT.read_text())["project"]["optional-dependencies"]["bench"]
    latest = next(p for p in bench if p.startswith("mujoco=="))
    assert _version(pins[0]) < _version(latest)
    assert mc.folder(pins).name == f"mujoco-{pins[0].partition('==')[2]}"
