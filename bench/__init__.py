"""Benchmarks of the generated C against the alternatives a user would pick.

``python -m hmgen.bench --out out/bench [--quick]`` (``make bench``): C-level
timings (bench/csrc/bench_c.c), SymPy lambdify, CasADi from Python, the numpy
reference, MuJoCo (bench/mujoco_fivebar.py), the closed loop, the batch API,
the derivation cost and an operation-count floor; see BENCHMARKS.md.
"""
