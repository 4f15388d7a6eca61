"""Covariance at lags (4.7) by the composite Gauss–Legendre rule; conventions of ERRATA 15."""

import numpy as np
import pytest
from scipy import integrate

from torchbuffet.errors import ConfigurationError
from torchbuffet.wind import WindField
from torchbuffet.wind.covariance import (
    FOLDED_ALIASES,
    covariance_from_spectrum,
    folded_spectrum,
    frequency_rule,
    resolve_upper_limit,
    target_spectrum,
)

DT = 0.1
F_N = 0.5 / DT


def lorentz(sigma2, T):
    """S(f) = 4σ²T / (1 + (2πfT)²) ↔ R(τ) = σ² e^{−|τ|/T}."""
    return lambda f: (4 * sigma2 * T / (1 + (2 * np.pi * f * T) ** 2))[:, None]


def test_given_rule_when_built_then_weights_sum_to_interval_and_nodes_inside():
    nodes, w = frequency_rule(5.0, 3.2, nodes_per_panel=16)
    assert w.sum() == pytest.approx(5.0, rel=1e-13)
    assert nodes.min() > 0 and nodes.max() < 5.0
    assert np.all(np.diff(nodes) > 0)


def test_given_lorentzian_when_folded_convention_then_exponential_covariance():
    # Given the closed-form pair S(f) = 4σ²T/(1 + (2πfT)²) ↔ R(τ) = σ² e^{−τ/T}
    sigma2, T = 2.5, 1.0
    F, mode = resolve_upper_limit("folded", DT)
    assert mode == "folded" and F == pytest.approx((2 * FOLDED_ALIASES + 1) * F_N)
    lags = DT * np.arange(0, 41)
    # When integrated to F = 101 f_N ("folded")
    R = covariance_from_spectrum(lorentz(sigma2, T), lags, F)[:, 0]
    # Then R matches up to the truncated tail, |∫_F^∞ S cos| <= ∫_F^∞ S <= σ²/(π² T F)
    bound = sigma2 / (np.pi**2 * T * F)
    assert np.max(np.abs(R - sigma2 * np.exp(-lags / T))) <= bound + 1e-12


def test_given_exponential_spectrum_when_nyquist_convention_then_truncated_closed_form():
    # S(f) = (σ²/f0) e^{−f/f0}: ∫_0^F e^{−af} cos(bf) df = Re[(1 − e^{−(a − ib)F})/(a − ib)].
    sigma2, f0 = 3.0, 0.7
    lags = DT * np.arange(0, 33)
    F, mode = resolve_upper_limit("nyquist", DT)
    assert (F, mode) == (F_N, "nyquist")
    R = covariance_from_spectrum(lambda f: (sigma2 / f0 * np.exp(-f / f0))[:, None], lags, F)
    s = 1 / f0 - 2j * np.pi * lags
    exact = sigma2 / f0 * np.real((1 - np.exp(-s * F)) / s)
    assert np.allclose(R[:, 0], exact, rtol=0, atol=1e-12 * sigma2)


def test_given_band_limited_white_noise_when_explicit_limit_then_sinc():
    # S = σ²/B on [0, B]  ↔  R(τ) = σ² sin(2πBτ)/(2πBτ), at lags that are not multiples of Δt.
    sigma2, B = 1.7, 3.3
    lags = np.linspace(0.0, 5.0, 37)
    R = covariance_from_spectrum(lambda f: np.full((f.size, 1), sigma2 / B), lags, B)[:, 0]
    assert np.allclose(R, sigma2 * np.sinc(2 * B * lags), atol=1e-12)


def test_given_white_noise_beyond_nyquist_when_nyquist_convention_then_discrete_white_noise():
    # White up to B > f_N: integrating to f_N keeps σ² f_N / B at lag 0 and nothing at jΔt.
    sigma2, B = 2.0, 12.0
    lags = DT * np.arange(0, 10)
    R = covariance_from_spectrum(lambda f: np.full((f.size, 1), sigma2 / B), lags, F_N)[:, 0]
    assert R[0] == pytest.approx(sigma2 * F_N / B, rel=1e-13)
    assert np.allclose(R[1:], 0.0, atol=1e-13)


def test_given_coarse_rule_when_error_estimate_then_it_bounds_the_true_error():
    # With only 4 Gauss points per panel the rule is visibly inexact; the returned estimate
    # (|Q_m − Q_{m/2}|) must still cover the true error against the closed form.
    sigma2, f0 = 1.0, 0.3
    lags = DT * np.arange(0, 65)
    spec = lambda f: (sigma2 / f0 * np.exp(-f / f0))[:, None]  # noqa: E731
    R, err = covariance_from_spectrum(spec, lags, F_N, nodes_per_panel=4, return_error=True)
    s = 1 / f0 - 2j * np.pi * lags
    true = np.abs(R[:, 0] - sigma2 / f0 * np.real((1 - np.exp(-s * F_N)) / s))
    assert true.max() > 1e-12  # the test is not vacuous
    assert np.all(true <= err[:, 0] + 1e-15)


def test_given_far_davenport_pair_when_covariance_then_matches_adaptive_quadrature():
    # The far pair (1186 m at 42 m/s, coherence exp(−f·226 s)) concentrates at f < 0.01 Hz; an
    # independent adaptive QUADPACK integration with breakpoints is the reference.
    pts = np.array([[0.0, 0.0, 55.0], [1186.34, 0.0, 55.0]])
    wind = WindField.qingzhou().with_points(pts)
    R, err = wind.covariance("u", DT, 8, return_error=True)
    S = wind.spectra["u"]
    U = wind.mean_speed
    c = 2 * 8 * 1186.34 / (2 * 42.0)

    def integrand(f, tau):
        return (
            S(np.array([f]), pts[:1, 2], U[:1])[0, 0] * np.exp(-c * f) * np.cos(2 * np.pi * f * tau)
        )

    for j in (0, 3, 8):
        ref = integrate.quad(
            integrand,
            0,
            F_N,
            args=(j * DT,),
            points=[1e-3, 1e-2, 0.1],
            limit=400,
            epsabs=1e-13,
            epsrel=1e-12,
        )[0]
        assert R[j, 0, 1] == pytest.approx(ref, abs=1e-10)
    assert np.max(err) < 1e-8


def test_given_field_when_covariance_then_symmetric_and_zero_lag_is_nyquist_variance():
    wind = WindField.qingzhou(n_pts=6)
    R = wind.covariance("w", DT, 4)
    assert R.shape == (5, 6, 6)
    assert np.allclose(R, np.swapaxes(R, 1, 2))
    # R(0) is ∫_0^{f_N} S: below the continuous variance by the energy above f_N.
    var_n = np.diag(R[0])
    var = wind.sigma("w") ** 2
    assert np.all(var_n < var) and np.all(var_n > 0.9 * var)
    assert np.allclose(wind.sigma("w", dt=DT) ** 2, var_n)


def test_given_lorentzian_when_folded_target_then_discrete_exponential_spectrum():
    # The sampled process e^{−|k|Δt/T} has the one-sided DTFT 2Δtσ²(1 − ρ²)/|1 − ρe^{−iω}|²,
    # ρ = e^{−Δt/T}; the folded Lorentzian with K aliases differs by the dropped aliases,
    # Σ_{k>K} [S(2kf_N + f) + S(2kf_N − f)] <= 2 Σ_{k>K} σ²/(π² T (2k−1)² f_N²).
    sigma2, T = 1.0, 0.8
    f = np.linspace(0.0, F_N, 41)
    rho = np.exp(-DT / T)
    exact = 2 * DT * sigma2 * (1 - rho**2) / np.abs(1 - rho * np.exp(-2j * np.pi * f * DT)) ** 2
    S = folded_spectrum(lorentz(sigma2, T), f, DT)[:, 0]
    k = np.arange(FOLDED_ALIASES + 1, 200_000)
    bound = 2 * np.sum(sigma2 / (np.pi**2 * T * (2 * k - 1) ** 2 * F_N**2))
    assert np.max(np.abs(S - exact)) <= bound
    assert np.allclose(
        target_spectrum(lorentz(sigma2, T), f, DT, "nyquist")[:, 0], lorentz(sigma2, T)(f)[:, 0]
    )


def test_given_bad_limits_when_resolved_then_error():
    with pytest.raises(ConfigurationError, match="'nyquist', 'folded'"):
        resolve_upper_limit("infinite", DT)
    with pytest.raises(ConfigurationError):
        resolve_upper_limit(-1.0, DT)
    with pytest.raises(ConfigurationError, match="values in"):
        folded_spectrum(lorentz(1.0, 1.0), [6.0], DT)
