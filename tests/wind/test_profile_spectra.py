"""Mean profiles (3.2)–(3.8), spectra (3.10)–(3.23) and coherence (3.21), (3.24), (4.9)."""

import numpy as np
import pytest
from scipy import special

from torchbuffet.errors import ConfigurationError, ShapeError, UnknownNameError
from torchbuffet.wind import profile as prof
from torchbuffet.wind import spectra as sp
from torchbuffet.wind.coherence import (
    COHERENCE,
    DavenportCoherence,
    HorizontalCoherence,
    evaluate_coherence,
    make_coherence,
)

# ------------------------------------------------------------------------------------ profiles


def test_given_qingzhou_deck_speed_when_log_law_then_U10_and_u_star_follow_section_6_3():
    # Given U(55 m) = 42 m/s over z0 = 0.01 m (Section 6.3, ERRATA 7)
    p = prof.LogProfile(z0=0.01, U_ref=42.0, z_ref=55.0)
    # Then the log law gives U10 = 42 ln(1000)/ln(5500) and u* = 0.4·42/ln(5500)
    assert p.U10 == pytest.approx(42.0 * np.log(1000) / np.log(5500), rel=1e-14)
    assert p.U10 == pytest.approx(33.69, abs=0.01)
    assert p.u_star == pytest.approx(0.4 * 42.0 / np.log(5500), rel=1e-14)
    assert float(p.speed(55.0)) == pytest.approx(42.0, rel=1e-14)


def test_given_log_law_when_power_exponent_from_3_4_then_local_slopes_match_at_z_ref():
    # d ln U / d ln z of the log law is 1/ln(z/z0): (3.4) is exactly that slope at z_ref.
    z0, z_ref = 0.4, 10.0
    alpha = prof.power_law_exponent(z0, z_ref)
    h = 1e-6
    U = prof.LogProfile(z0=z0, U_ref=25.0).speed(z_ref * np.exp([-h, h]))
    assert np.log(U[1] / U[0]) / (2 * h) == pytest.approx(alpha, rel=1e-8)
    pw = prof.PowerProfile.from_roughness(z0, 25.0)
    assert float(pw.speed(10.0)) == pytest.approx(25.0)


def test_given_intensities_when_times_speed_then_sigma_over_u_star_is_2_5_and_1_375():
    z, z0 = np.array([20.0, 55.0]), 0.01
    U = prof.log_law(z, u_star=2.0, z0=z0)
    assert np.allclose(prof.turbulence_intensity(z, z0, "u") * U, 2.5 * 2.0)
    assert np.allclose(prof.turbulence_intensity(z, z0, "w") * U, 0.55 / 0.4 * 2.0)
    assert np.allclose(prof.turbulence_intensity(z, z0, "v") * U, 2.2 * 2.0)


@pytest.mark.parametrize(
    "call",
    [
        lambda: prof.LogProfile(z0=0.01, U_ref=-1.0),
        lambda: prof.LogProfile(z0=0.0, U_ref=30.0),
        lambda: prof.LogProfile(z0=0.01, U_ref=30.0).speed([5.0, 0.005]),
        lambda: prof.LogProfile(z0=0.01, U_ref=30.0).speed([-3.0]),
        lambda: prof.friction_velocity(30.0, 10.0, 0.01, z_d=9.995),
        lambda: prof.power_law([10.0], U_ref=30.0, alpha=0.16, z_ref=-10.0),
        lambda: prof.turbulence_intensity(10.0, 0.01, "x"),
    ],
)
def test_given_bad_heights_or_speeds_when_profile_then_clear_error(call):
    with pytest.raises(ConfigurationError, match="expected"):
        call()


# ------------------------------------------------------------------------------------ spectra

Z = np.array([10.0, 55.0, 120.0])
U = np.array([30.0, 42.0, 47.0])
PROFILE = prof.LogProfile(z0=0.01, U_ref=42.0, z_ref=55.0)

ALL_SPECTRA = [
    sp.Davenport(U10=33.7, K=0.00335),
    sp.Kaimal(z0=0.01),
    sp.Eurocode(z0=0.01),
    sp.VonKarman(z0=0.01),
    sp.VonKarman(z0=0.05, length_scale=lambda z: 50.0 + z),
    sp.LumleyPanofsky(z0=0.01),
    sp.PanofskyPrinted(z0=0.01),
    sp.KaimalVertical(z0=0.01),
    sp.VonKarmanVertical(z0=0.01),
]


@pytest.mark.parametrize("S", ALL_SPECTRA, ids=lambda s: type(s).__name__)
def test_given_spectrum_when_integrated_then_equals_closed_form_variance(S):
    # quad_vec runs at epsrel 1e-10 on decade panels; the closed forms are exact, so a relative
    # 1e-8 leaves room only for the quadrature's own error.
    numeric = sp.spectrum_variance(S, Z, U)
    assert np.allclose(numeric, S.variance(Z, U), rtol=1e-8, atol=0)


def test_given_davenport_when_variance_and_peak_then_3_16_and_3_17_hold():
    K, U10 = 0.003, 30.0
    S = sp.Davenport(U10=U10, K=K)
    assert S.variance(Z, U) == pytest.approx(np.full(3, 6 * K * U10**2))
    # Peak of S(n) at x² = 3/5, i.e. n = √0.6 U10/1200 = 6.455e-4 U10 with S_max = 1986 K U10.
    f_peak = np.sqrt(0.6) * U10 / 1200
    assert f_peak == pytest.approx(6.4550e-4 * U10, rel=1e-4)
    f = f_peak * np.array([0.999, 1.0, 1.001])
    s = S(f, Z[:1], U[:1])[:, 0]
    assert s[1] > s[0] and s[1] > s[2]
    assert s[1] == pytest.approx(1986 * K * U10, rel=5e-4)  # (3.17) prints 4 digits


def test_given_consistent_K_when_davenport_then_sigma_u_is_sqrt6_u_star():
    S = sp.Davenport.from_profile(PROFILE)
    assert S.K == pytest.approx(0.00335, abs=1e-5)
    assert np.sqrt(S.variance(Z, U))[0] == pytest.approx(np.sqrt(6) * PROFILE.u_star, rel=1e-12)
    assert sp.Davenport.from_profile(PROFILE, K="matlab").K == sp.DAVENPORT_K_MATLAB


def test_given_lumley_panofsky_when_normalised_then_1_67_and_printed_form_0_50():
    # ERRATA 2: the corrected form gives σ_w ≈ 1.29 u*, the printed one 0.50 u*².
    lp = sp.LumleyPanofsky(z0=0.01)
    assert lp.normalised_variance() == pytest.approx(1.673, abs=1e-3)
    assert np.sqrt(lp.normalised_variance()) == pytest.approx(1.29, abs=0.005)
    assert sp.PanofskyPrinted(z0=0.01).normalised_variance() == pytest.approx(0.504)
    # The von Kármán constants integrate to ~1 by design.
    assert sp.VonKarman.normalised_variance() == pytest.approx(1.0, abs=5e-4)
    assert sp.VonKarmanVertical.normalised_variance() == pytest.approx(1.0, abs=5e-4)
    ref = 4 * np.sqrt(np.pi) / 2 * special.gamma(1 / 3) / special.gamma(5 / 6) / np.sqrt(70.8)
    assert sp.VonKarman.normalised_variance() == pytest.approx(ref, rel=1e-14)


@pytest.mark.parametrize("S", ALL_SPECTRA, ids=lambda s: type(s).__name__)
def test_given_any_spectrum_when_f_is_zero_then_finite_and_nonnegative(S):
    val = S(np.array([0.0, 1e-9, 50.0]), Z, U)
    assert val.shape == (3, 3)
    assert np.all(np.isfinite(val)) and np.all(val >= 0)


def test_given_registry_when_names_and_callables_then_resolved_or_listed():
    assert isinstance(sp.make_spectrum("u", "davenport", PROFILE), sp.Davenport)
    assert isinstance(sp.make_spectrum("w", "panofsky", PROFILE), sp.LumleyPanofsky)
    assert sp.make_spectrum("w", "panofsky_printed", PROFILE).form == "printed"

    def user(f, z, U):
        return np.ones((len(f), len(z)))

    assert sp.make_spectrum("u", user) is user
    with pytest.raises(UnknownNameError, match=r"'davenport'.*'kaimal'"):
        sp.make_spectrum("u", "harris", PROFILE)
    with pytest.raises(ConfigurationError, match="unknown option"):
        sp.make_spectrum("u", user, K=0.1)
    with pytest.raises(UnknownNameError):
        make_coherence("krenk")
    assert set(COHERENCE) >= {"davenport", "horizontal"}


def test_given_bad_user_spectrum_when_evaluated_then_shape_or_sign_error():
    f = np.array([0.1, 1.0])
    with pytest.raises(ShapeError, match=r"expected shape \(n_f, n_pts\) = \(2, 3\)"):
        sp.evaluate_spectrum(lambda f, z, U: np.ones(len(f)), f, Z, U)
    with pytest.raises(ConfigurationError, match="cannot be negative"):
        sp.evaluate_spectrum(lambda f, z, U: -np.ones((len(f), len(z))), f, Z, U)
    with pytest.raises(ConfigurationError, match="finite"):
        sp.evaluate_spectrum(lambda f, z, U: np.full((len(f), len(z)), np.nan), f, Z, U)
    with pytest.raises(ConfigurationError, match="z - z_d > z0"):
        sp.LumleyPanofsky(z0=20.0)(f, Z, U)
    with pytest.raises(ConfigurationError, match="values > 0"):
        sp.Kaimal(z0=0.01)(f, Z, -U)


# ------------------------------------------------------------------------------------ coherence

PTS = np.array([[0.0, 0.0, 50.0], [10.0, 0.0, 50.0], [0.0, 5.0, 50.0], [0.0, 0.0, 40.0]])
UP = np.array([40.0, 40.0, 40.0, 38.0])


def test_given_davenport_coherence_when_zero_separation_then_one_and_symmetric():
    f = np.array([0.0, 0.1, 1.0])
    pts = np.vstack([PTS, PTS[:1]])  # a coincident pair (0, 4)
    C = evaluate_coherence(DavenportCoherence(), f, pts, np.append(UP, UP[0]))
    assert np.allclose(np.diagonal(C, axis1=1, axis2=2), 1.0)
    assert np.allclose(C[:, 0, 4], 1.0)
    assert np.allclose(C, np.swapaxes(C, 1, 2))
    assert np.allclose(C[0], 1.0)  # f = 0


def test_given_davenport_coherence_when_axis_separations_then_4_9_with_global_frame_coefficients():
    f = 0.2
    C = DavenportCoherence(Cx=8, Cy=16, Cz=10)(np.array([f]), PTS, UP)[0]
    assert C[0, 1] == pytest.approx(np.exp(-2 * f * 8 * 10.0 / 80.0))  # Δx along the deck
    assert C[0, 2] == pytest.approx(np.exp(-2 * f * 16 * 5.0 / 80.0))  # Δy downwind
    assert C[0, 3] == pytest.approx(np.exp(-2 * f * 10 * 10.0 / 78.0))  # Δz, U_i + U_j


def test_given_w_coherence_when_same_height_then_3_24_and_vertical_offset_ignored():
    f = np.array([0.3])
    C = HorizontalCoherence(C=8)(f, PTS, UP)[0]
    assert C[0, 1] == pytest.approx(np.exp(-8 * 0.3 * 10.0 / 40.0))
    assert C[0, 3] == pytest.approx(1.0)  # only the horizontal distance counts


def test_given_exponential_coherence_when_many_points_then_matrix_positive_definite():
    # exp(−c·distance) is a positive definite kernel in any dimension (Laplace kernel), which
    # the Cholesky factorisations of the SRM and of R(0) rely on.
    rng = np.random.default_rng(3)
    pts = rng.uniform([0, -5, 20], [300, 5, 60], size=(30, 3))
    C = DavenportCoherence()(np.array([0.01, 0.5]), pts, np.full(30, 40.0))
    assert np.linalg.eigvalsh(C).min() > 0


def test_given_bad_user_coherence_when_evaluated_then_error():
    with pytest.raises(ShapeError):
        evaluate_coherence(lambda f, p, U: np.ones((len(f), 2, 2)), [0.1], PTS, UP)
    with pytest.raises(ConfigurationError, match=r"\|Coh\| <= 1"):
        evaluate_coherence(lambda f, p, U: 2 * np.ones((len(f), 4, 4)), [0.1], PTS, UP)
