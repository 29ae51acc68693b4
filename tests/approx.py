"""The shared approx-assert: its failure message prints both arrays."""

from __future__ import annotations

import numpy as np

from hmgen.verify.sampling import TOLERANCE_REL


def assert_approx(actual, expected, rtol=TOLERANCE_REL, scale=None, what="", atol=0.0):
    """Assert max|actual - expected| <= atol + rtol * scale.

    ``scale`` defaults to max|expected|.  On failure the message prints both
    arrays, their difference and the achieved relative error.
    """
    a, e = np.asarray(actual, float), np.asarray(expected, float)
    if a.shape != e.shape:
        raise AssertionError(f"{what}: shape {a.shape} != {e.shape}")
    if scale is None:
        scale = float(np.max(np.abs(e))) if e.size else 0.0
    err = float(np.max(np.abs(a - e))) if a.size else 0.0
    bound = atol + rtol * scale
    if not (np.all(np.isfinite(a)) and err <= bound):
        with np.printoptions(precision=17, linewidth=120):
            raise AssertionError(
                f"{what}: max|actual - expected| = {err:.3e} > {bound:.3e} "
                f"(rtol={rtol:g}, scale={scale:.3e}, atol={atol:g}, rel={err / scale if scale else float('inf'):.3e})\n"
                f"actual   = {a!r}\nexpected = {e!r}\ndiff     = {a - e!r}")
