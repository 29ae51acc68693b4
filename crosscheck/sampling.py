"""The states every numeric check is judged at.

Table 1, Table 2 and random parameter sets near Table 2, both assembly
modes, random angles, rates and accelerations; Table 1 is symmetric in links
3 and 4 and hides index typos, so every verdict also rests on the other
sets.  Every draw is seeded and rounded to six decimals, so a counterexample
printed in the report is the exact state that was evaluated, and a rerun
writes the same bytes.
"""

from __future__ import annotations

import math

import numpy as np

SEED = 2006
MIN_SIN = 0.2      # |sin(q4 - q3)| of a sampled state: well away from the singularities of A34
PERTURB = (0.75, 1.25)   # random sets scale each Table 2 value (gravity excepted) by a factor in this range

# The state every counterexample is taken at when the error shows there:
# Table 2 (asymmetric), the paper's assembly branch, moderate motion.
CANONICAL = dict(set="Table 2", mode=1, q=(0.4, 0.3), dq=(1.5, -0.8), ddq=(0.5, 1.2))


def rounded(x, nd=6):
    return float(round(float(x), nd))


def parameter_sets(ctx, n_random: int, rng: np.random.Generator):
    """[(label, p)]: Tables 1 and 2, then ``n_random`` perturbations of Table 2."""
    sets = [(label, p) for label, p in ctx.tables.items()]
    base = ctx.tables["Table 2"]
    free = [i for i, role in enumerate(ctx.meta.roles) if role != "gravity"]
    for k in range(n_random):
        f = dict(zip(free, rng.uniform(*PERTURB, len(free))))
        sets.append((f"random {k + 1}", tuple(rounded(v * f[i]) if i in f else v for i, v in enumerate(base))))
    return sets


def sample_states(ctx, n_per_mode: int, n_random: int, seed: int = SEED, min_sin: float = MIN_SIN):
    """The canonical state, then ``n_per_mode`` states per parameter set and mode."""
    rng = np.random.default_rng(seed)
    c = CANONICAL
    states = [ctx.state(ctx.tables[c["set"]], c["mode"], c["q"], c["dq"], c["ddq"], c["set"])]
    for label, p in parameter_sets(ctx, n_random, rng):
        for mode in (1, -1):
            k = 0
            for _ in range(2000):
                if k == n_per_mode:
                    break
                q = (rounded(rng.uniform(-math.pi, math.pi)), rounded(rng.uniform(-math.pi, math.pi)))
                dq = (rounded(rng.uniform(-3, 3)), rounded(rng.uniform(-3, 3)))
                ddq = (rounded(rng.uniform(-10, 10)), rounded(rng.uniform(-10, 10)))
                q3, q4, w2 = ctx.solve_loop(p, mode, q)
                if not (w2 > 0 and abs(math.sin(q4 - q3)) > min_sin):
                    continue
                states.append(ctx.state(p, mode, q, dq, ddq, label))
                k += 1
    return states


def run_states(ctx):
    """The sampled states of this context's sizes (built once per context)."""
    s = ctx.sizes
    return ctx.memo("states", lambda: sample_states(ctx, s.n_per_mode, s.n_random))
