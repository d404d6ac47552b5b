import numpy as np
import pytest
from numpy.testing import assert_allclose

from drake_flight.core.linalg import solve_spd


def test_solve_spd_matches_numpy_and_rejects_indefinite(rng):
    A = rng.normal(size=(7, 7))
    A = A @ A.T + np.eye(7)
    B = rng.normal(size=(7, 3))
    assert_allclose(solve_spd(A, B), np.linalg.solve(A, B), rtol=1e-10)
    assert_allclose(solve_spd(A, B[:, 0]), np.linalg.solve(A, B[:, 0]), rtol=1e-10)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        solve_spd(-A, B)
