"""LinearSelfExcited: the frequency-domain operator and the state matrix describe the same system."""

import numpy as np
import pytest

from torchbuffet.aero.self_excited import LinearSelfExcited
from torchbuffet.errors import ConfigurationError


def _operator(n=3, n_lag=2, seed=1):
    rng = np.random.default_rng(seed)
    return LinearSelfExcited(
        U=30.0,
        stiffness=0.1 * rng.normal(size=(n, n)),
        damping=0.05 * rng.normal(size=(n, n)),
        mass=0.01 * rng.normal(size=(n, n)),
        lag_rates=rng.uniform(0.2, 2.0, n_lag),
        lag_gains=0.1 * rng.normal(size=(n_lag, n, n)),
        model="rational",
    )


def test_given_operator_when_forced_harmonically_then_state_space_matches_transfer():
    # Given a coupled system, when it is driven by a unit harmonic modal force, the steady state
    # from the first-order state matrix equals [-ω²(M - M_ae) + iω(C - C_ae) + K - K_ae - Σ...]⁻¹.
    op = _operator()
    n = op.n_modes
    m = np.eye(n)
    k = np.diag([1.5, 2.0, 3.5]) ** 2
    c = 2 * 0.02 * np.sqrt(k)
    a = op.state_matrix(m, c, k)
    minv = np.linalg.inv(m - op.mass)
    b = np.zeros((a.shape[0], n))
    b[n : 2 * n] = minv
    for w in (0.3, 1.7, 4.0):
        x = np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b)[:n]
        h = np.linalg.inv(-(w**2) * m + 1j * w * c + k - op.transfer(w)[0])
        np.testing.assert_allclose(x, h, rtol=1e-10, atol=1e-12)


def test_lag_rates_must_be_positive():
    with pytest.raises(ConfigurationError, match="lag_rates"):
        LinearSelfExcited(
            U=10,
            stiffness=np.zeros((1, 1)),
            damping=np.zeros((1, 1)),
            lag_rates=[-0.5],
            lag_gains=np.zeros((1, 1, 1)),
        )
