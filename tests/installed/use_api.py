"""Run from outside the checkout against an installed hmgen: the public API works.

The checks are consistency checks the library cannot fake: forward dynamics
inverts inverse dynamics, and the torque of a static pose is the gravity
vector the library reports separately.
"""

import sys
from pathlib import Path

import numpy as np

import hmgen

here = Path.cwd().resolve()
root = hmgen.ROOT.resolve()
assert hmgen.INSTALLED, f"hmgen imported from a checkout ({root}), not the installed package"
assert "site-packages" in root.parts, root
assert set(hmgen.__all__) <= set(dir(hmgen)), "an __all__ name is missing"

lib = hmgen.library("fivebar")
p = hmgen.load_params(hmgen.data_path("params/table1.toml"))
q, dq, ddq = np.array([0.4, 1.2]), np.array([0.3, -0.2]), np.array([1.0, 0.5])
tau = lib.inverse_dynamics(p, 1, q, dq, ddq)
back = lib.forward_dynamics(p, 1, q, dq, tau)
assert np.allclose(back, ddq, rtol=1e-12, atol=1e-12), (back, ddq)
g = lib.gravity_vector(p, 1, q)
assert np.allclose(lib.inverse_dynamics(p, 1, q, [0, 0], [0, 0]), g, rtol=1e-12, atol=1e-12)

for name in hmgen.mechanisms():
    hmgen.library(name)  # each packaged library loads, with its meta
scenario = hmgen.load_scenario(hmgen.scenario_path("paper"))
print(f"hmgen {hmgen.__version__} from {root}: tau = {tau}, "
      f"{len(hmgen.mechanisms())} libraries, scenario with {len(scenario.cases)} cases; ok")
sys.exit(0)
