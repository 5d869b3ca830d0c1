"""The attacker residual's non-negative least squares against SciPy's (another implementation of the method)."""

import numpy as np
import pytest
from scipy.optimize import nnls
from segame_planner.attacker import nonnegative_least_squares


@pytest.mark.parametrize("seed", range(40))
def test_nonnegative_least_squares_matches_scipy(seed):
    """Random tall, wide and badly scaled problems: the same residual, and multipliers never negative."""
    rng = np.random.default_rng(seed)
    m, n = int(rng.integers(4, 60)), int(rng.integers(1, 40))
    C = rng.normal(size=(m, n))
    if seed % 3 == 0:
        C[:, : n // 2] *= 1e-3
    d = rng.normal(size=m)
    reference, _ = nnls(C, d, maxiter=50 * n)
    lam = nonnegative_least_squares(C, d, max_iterations=50 * n)
    assert np.all(lam >= 0.0)
    assert np.linalg.norm(C @ lam - d) == pytest.approx(np.linalg.norm(C @ reference - d), abs=1e-9)
    if m > n and seed % 3:  # a unique minimiser: the multipliers themselves agree
        np.testing.assert_allclose(lam, reference, atol=1e-8)
