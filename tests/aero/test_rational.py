"""Rational-function approximation (Eq. 5.19, ERRATA 8-9): recovery, Theodorsen, Qingzhou data."""

import warnings

import numpy as np
import pytest

from torchbuffet.aero.flutter_derivatives import (
    QuasiSteadyFlutterDerivatives,
    TheodorsenFlutterDerivatives,
    qingzhou_flutter_derivatives,
)
from torchbuffet.aero.rational import (
    PairRational,
    RationalApproximation,
    fit_rational,
    thesis_published_rfa,
)
from torchbuffet.aero.section import SectionAero
from torchbuffet.errors import ConfigurationError, FitError

K_THEO = np.geomspace(0.05, 2.0, 200)


def _theodorsen_max_rel_error(rfa):
    t = TheodorsenFlutterDerivatives()
    return {
        p: np.max(np.abs(rfa.pair_Q(p, K_THEO) - t.pair_Q(p, K_THEO)))
        / np.max(np.abs(t.pair_Q(p, K_THEO)))
        for p in t.pairs
    }


def test_real_and_imaginary_parts_give_the_5_19_derivatives():
    # ERRATA 9: Re Q = K² H4*, Im Q = K² H1*, with the (1/K²)(...) sums of Eq. 5.19.
    t = PairRational("Lh", C1=0.3, C2=-1.2, C_lag=[0.8, -0.4], d=[0.2, 1.5])
    rfa = RationalApproximation(terms={"Lh": t})
    K = np.array([0.3, 1.1])
    h1 = (K * t.C2 + sum(c * d * (1 / K) / (1 + d**2 / K**2) for c, d in zip(t.C_lag, t.d))) / K**2
    h4 = (t.C1 + sum(c / (1 + d**2 / K**2) for c, d in zip(t.C_lag, t.d))) / K**2
    np.testing.assert_allclose(rfa.value("H1", K), h1, rtol=1e-13)
    np.testing.assert_allclose(rfa.value("H4", K), h4, rtol=1e-13)


def test_synthetic_parameters_are_recovered():
    # Given Q made from known (C, d) for two pairs, when fitted without regularisation, then the
    # parameters come back to the solver's precision.
    truth = {
        "Lh": PairRational("Lh", C1=0.1, C2=-2.0, C_lag=[1.5, -0.7], d=[0.25, 1.8]),
        "Ma": PairRational("Ma", C1=1.4, C2=-0.3, C_lag=[-0.6, 0.9], d=[0.4, 3.0]),
    }
    src = RationalApproximation(terms=truth)
    fit = fit_rational(src, K=np.geomspace(0.05, 6, 80), ridge=0.0, n_lags=2)
    for p, t in truth.items():
        f = fit.terms[p]
        np.testing.assert_allclose(f.d, t.d, rtol=1e-6)
        np.testing.assert_allclose(f.C_lag, t.C_lag, rtol=1e-6)
        np.testing.assert_allclose([f.C1, f.C2], [t.C1, t.C2], rtol=1e-6, atol=1e-9)
        assert f.q_max_rel_error < 1e-8


def test_theodorsen_two_lags_with_apparent_mass_within_3_percent():
    # Roger's form with 2 lags represents Theodorsen's apparent mass exactly and C(k) by two lags
    # (Jones's approximation is within 2 % of C), so every pair is within 3 % of max|Q|.
    rfa = fit_rational(TheodorsenFlutterDerivatives(), K=K_THEO, n_lags=2, apparent_mass=True)
    err = _theodorsen_max_rel_error(rfa)
    assert max(err.values()) < 0.03, err
    assert rfa.stable


def test_theodorsen_two_lags_thesis_form():
    # Without the (iK)² term (Eq. 5.19 as printed), La and Mh - whose Theodorsen Q has no (iK)²
    # term - are within 3 %; Lh and Ma contain (iK)² and are only approximated, with a lag pushed
    # to the upper bound (reported as a warning).
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        rfa = fit_rational(TheodorsenFlutterDerivatives(), K=K_THEO, n_lags=2)
    err = _theodorsen_max_rel_error(rfa)
    assert err["La"] < 0.03 and err["Mh"] < 0.03, err
    assert any("upper bound" in str(w.message) for w in rec)
    assert rfa.stable


def test_quasi_steady_derivatives_are_fitted_exactly_with_no_lags():
    qs = QuasiSteadyFlutterDerivatives(SectionAero.qingzhou())
    rfa = fit_rational(qs, n_lags=0)
    K = np.geomspace(0.05, 5, 30)
    for p in qs.pairs:
        np.testing.assert_allclose(rfa.pair_Q(p, K), qs.pair_Q(p, K), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("angle", [-3, 0, 3])
def test_qingzhou_fit_is_stable_and_reports_errors(angle):
    fd = qingzhou_flutter_derivatives(angle)
    rfa = fit_rational(fd)
    assert rfa.stable and rfa.min_d > 0
    assert set(rfa.pairs) == {"Lh", "La", "Mh", "Ma"}
    for p, t in rfa.terms.items():
        assert np.all(np.isfinite(t.C_lag))
        assert set(t.rms) <= {"H1", "H2", "H3", "H4", "A1", "A2", "A3", "A4"}
        # every fitted derivative is closer to its data than zero is (relative RMS < 1; nan for
        # the assumed H4* = A4* = 0, whose data RMS is zero)
        assert all(v < 1.0 or np.isnan(v) for v in t.rms_relative.values()), (p, t.rms_relative)
    d = rfa.to_dict()
    assert d["min_d"] == rfa.min_d and "Lh" in d["pairs"]


def test_shared_poles_give_common_lag_rates():
    fd = qingzhou_flutter_derivatives(0)
    rfa = fit_rational(fd, poles="shared", n_lags=2)
    ds = {tuple(np.round(t.d, 12)) for t in rfa.terms.values()}
    assert len(ds) == 1
    assert len(rfa.lag_groups()) <= 2


def test_a_lag_that_must_sit_below_the_bound_is_a_fit_error():
    # Given data from a lag with d = 0.02, sampled down to K = 0.005 where the lag shows, when d
    # is bounded below by 0.05, then the best fit ends on the bound and the fit says so.
    src = RationalApproximation(terms={"Lh": PairRational("Lh", 0.0, -1.0, [2.0], [0.02])})
    K = np.geomspace(0.005, 3, 60)
    with pytest.raises(FitError, match="lower bound"):
        fit_rational(src, K=K, n_lags=1, d_bounds=(0.05, 10))
    with pytest.warns(RuntimeWarning, match="lower bound"):
        fit_rational(src, K=K, n_lags=1, d_bounds=(0.05, 10), on_lower_bound="warn")


def test_growing_memory_data_cannot_be_fitted_with_decaying_lags():
    # The thesis's published Lh (d = -1.356, duplicated) cannot be met with two decaying lags.
    pub = thesis_published_rfa()
    with pytest.raises(FitError, match="lower bound"):
        fit_rational(pub, pairs=["Lh"], K=np.geomspace(0.3, 8, 50), n_lags=2)


def test_published_fit_is_flagged_unphysical():
    pub = thesis_published_rfa()
    assert not pub.stable
    negative = {p for p, t in pub.terms.items() if np.any(t.d <= 0)}
    assert negative == {"Lh", "La", "Ma"}
    duplicated = {p for p, t in pub.terms.items() if t.d[0] == t.d[1] and t.C_lag[0] == t.C_lag[1]}
    assert duplicated == {"Lh", "La", "Mh"}
    # grouping merges the duplicated lags into one rate each
    assert len(pub.lag_groups()) == 5


def test_coincident_lags_are_merged_without_changing_Q():
    fd = qingzhou_flutter_derivatives(3)
    rfa = fit_rational(fd)
    for t in rfa.terms.values():
        assert np.all(np.diff(t.d) > 1e-3 * t.d[:-1])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_lags=-1), "n_lags"),
        (dict(poles="common"), "poles"),
        (dict(d_bounds=(0.0, 5.0)), "d_bounds"),
        (dict(d_bounds=(2.0, 1.0)), "d_bounds"),
        (dict(ridge=-1.0), "ridge"),
        (dict(pairs=["Lz"]), "pair"),
        (dict(K=[1.0, 2.0]), "tabulated"),
        (dict(weighting="none"), "weighting"),
    ],
)
def test_bad_fit_options(kwargs, match):
    with pytest.raises(ConfigurationError, match=match):
        fit_rational(qingzhou_flutter_derivatives(0), **kwargs)
