"""The exact lag-state update (ERRATA 10) against direct quadrature of the convolution (5.22)."""

import math

import numpy as np
import pytest
import torch
from scipy.integrate import quad

from torchbuffet.dynamics import Newmark, lag_coefficients

from ._systems import coupled_system


def _convolution_of_piecewise_linear(t, q, lam):
    """I(t_j) = ∫_{t_0}^{t_j} e^{-λ(t_j - τ)} q̇(τ) dτ for q linear between samples, by quadrature."""
    out = np.zeros(len(t))
    for j in range(1, len(t)):
        total = 0.0
        for i in range(j):
            slope = (q[i + 1] - q[i]) / (t[i + 1] - t[i])
            val, _ = quad(
                lambda s, tj=t[j]: math.exp(-lam * (tj - s)), t[i], t[i + 1], epsabs=0, epsrel=1e-13
            )
            total += slope * val
        out[j] = total
    return out


def _recursions(q, lam, dt):
    e, g = (a[0] for a in lag_coefficients([lam], dt))
    exact = np.zeros(len(q))
    printed = np.zeros(len(q))
    for j in range(1, len(q)):
        exact[j] = e * exact[j - 1] + g * (q[j] - q[j - 1])
        # Eq. (5.23) as printed: I_j = e I_{j-1} + e Δδ, the increment of the step decayed over
        # the whole step (the reading most favourable to it).
        printed[j] = e * printed[j - 1] + e * (q[j] - q[j - 1])
    return exact, printed


@pytest.mark.parametrize("lam_dt", [0.05, 0.5, 2.0])
def test_given_piecewise_linear_motion_when_lag_updated_then_exact_convolution(lam_dt):
    # Given random piecewise-linear motion sampled at Δt and a lag rate λ,
    rng = np.random.default_rng(11)
    dt, n = 0.1, 40
    lam = lam_dt / dt
    t = dt * np.arange(n)
    q = np.cumsum(rng.normal(size=n))
    ref = _convolution_of_piecewise_linear(t, q, lam)
    exact, printed = _recursions(q, lam, dt)
    # when advanced by the exact update, then it reproduces the convolution to round-off
    # (quadrature at rtol 1e-13);
    scale = np.abs(ref).max()
    assert np.abs(exact - ref).max() <= 1e-12 * scale
    # while the printed recursion (5.23) does not: its local error is the difference between
    # e^{-λΔt} and (1 - e^{-λΔt})/(λΔt), about λΔt/2 of the step increment.
    assert np.abs(printed - ref).max() >= 0.1 * (lam_dt / 2) * scale


def test_given_smooth_motion_when_step_refined_then_exact_update_is_second_order_and_printed_first():
    # Given q = sin ωt, the convolution has the closed form
    # I(t) = ω/(λ² + ω²) [λ cos ωt + ω sin ωt - λ e^{-λt}],
    lam, omega, t_end = 1.5, 2.0, 5.0

    def closed(t):
        return (
            omega
            / (lam**2 + omega**2)
            * (lam * np.cos(omega * t) + omega * np.sin(omega * t) - lam * np.exp(-lam * t))
        )

    errs_exact, errs_printed = [], []
    for n in (100, 200, 400):
        dt = t_end / n
        t = dt * np.arange(n + 1)
        exact, printed = _recursions(np.sin(omega * t), lam, dt)
        errs_exact.append(np.abs(exact - closed(t)).max())
        errs_printed.append(np.abs(printed - closed(t)).max())
    # when Δt is halved, then the exact-update error falls 4x (second order, the interpolation
    # error of q) and that of (5.23) 2x (first order). Asymptotic ratios are reached to O(Δt),
    # here within 5 %, so the observed orders are within 0.1 of 2 and 1.
    p_exact = np.log2(np.array(errs_exact[:-1]) / errs_exact[1:])
    p_printed = np.log2(np.array(errs_printed[:-1]) / errs_printed[1:])
    assert np.all(np.abs(p_exact - 2) < 0.1), p_exact
    assert np.all(np.abs(p_printed - 1) < 0.1), p_printed


def test_given_integrator_when_run_then_lag_states_are_the_convolution_of_its_own_motion():
    # The integrator's lag state y_k(t_N) is ∫ e^{-λ_k(t_N - τ)} q̇(τ) dτ of the piecewise-linear
    # interpolation of its own displacement samples (y = 0 at the start): ERRATA 10, not (5.23).
    m, c, k, op = coupled_system()
    dt, n_steps = 0.05, 60
    nm = Newmark(m, c, k, dt, self_excited=op)
    rng = np.random.default_rng(12)
    s0 = nm.initial_state(1, q0=rng.normal(size=(1, 3)), q_dot0=rng.normal(size=(1, 3)))
    s1, tr = nm.run(torch.tensor(rng.normal(size=(n_steps, 1, 3))), s0)
    q = np.vstack([s0.q.numpy(), tr.q[:, 0].numpy()])  # (n_steps + 1, n_modes)
    t = dt * np.arange(n_steps + 1)
    for kk, lam in enumerate(op.lag_rates):
        for mode in range(3):
            ref = _convolution_of_piecewise_linear(t, q[:, mode], lam)[-1]
            assert s1.lag[0, kk, mode].item() == pytest.approx(ref, rel=1e-11, abs=1e-13)
