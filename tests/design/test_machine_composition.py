"""The counterweight composition keeps the parts' zeroth, first and second moments about the joint."""

import numpy as np

from hmgen.design.machine.composition import Part, compose, scaled_bar


def test_composite_has_the_parts_mass_first_and_second_moments():
    rng = np.random.default_rng(7)
    for _ in range(20):
        parts = [Part(rng.uniform(0.1, 3), rng.uniform(-0.2, 0.3), rng.uniform(0, 0.01)) for _ in range(4)]
        c = compose(parts[0], parts[1:])
        m = sum(p.mass for p in parts)
        first = sum(p.mass * p.position for p in parts)
        second = sum(p.inertia + p.mass * p.position ** 2 for p in parts)   # about the proximal joint
        assert np.isclose(c.mass, m, rtol=1e-14)
        assert np.isclose(c.mass * c.position, first, rtol=1e-12)
        assert np.isclose(c.inertia + c.mass * c.position ** 2, second, rtol=1e-12)


def test_stretched_bar_keeps_its_linear_density_and_radius_of_gyration_ratio():
    bar = Part(0.38, 0.125, 0.004002)
    s = scaled_bar(bar, 0.5, 0.25)
    assert np.isclose(s.mass / 0.5, bar.mass / 0.25)
    assert np.isclose(s.position / 0.5, bar.position / 0.25)
    assert np.isclose(s.inertia / (s.mass * 0.5 ** 2), bar.inertia / (bar.mass * 0.25 ** 2))
