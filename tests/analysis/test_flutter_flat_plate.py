"""Flat-plate flutter with the aerodynamics package's operators, against the independent solution.

The structure is the rigid-section "deck" of :meth:`FlatPlateSection.modal_model`: one heave and
one pitch mode on a unit span, generalised masses m and I. Its parameters (the default
:class:`~torchbuffet.analysis.flat_plate.FlatPlateSection`) are those of a bridge-like plate:

    B = 30 m, m = 20 000 kg/m, I = 2.5e6 kg m²/m, f_h = 0.2 Hz, f_α = 0.5 Hz, ζ = 0,
    ρ = 1.225 kg/m³, elastic axis and mass centre at mid-chord (a = x_α = 0),
    μ = m/(πρb²) = 23.1, r/b = 0.745, f_α/f_h = 2.5.

The aerodynamics enter through the aero package: Theodorsen's flutter derivatives
(:class:`~torchbuffet.aero.TheodorsenFlutterDerivatives`) projected on the modes by
:func:`~torchbuffet.aero.frequency_domain_operator` (the ``"tabulated"`` model), and their
rational fits (:func:`~torchbuffet.aero.fit_rational`) as state-space operators (the
``"rational"`` model). The reference is the k-method solution of Theodorsen's determinant in his
own sign convention (:func:`~torchbuffet.analysis.flat_plate.classical_flutter`), which uses no
aero code.
"""

import warnings

import numpy as np
import pytest

from torchbuffet.aero import TheodorsenFlutterDerivatives, fit_rational
from torchbuffet.analysis import (
    pk_flutter,
    self_excited_factory,
    self_excited_operator,
    state_space_flutter,
)
from torchbuffet.analysis.flat_plate import (
    FlatPlateOperator,
    FlatPlateSection,
    classical_flutter,
)
from torchbuffet.errors import ConfigurationError

PLATE = FlatPlateSection()
SPEEDS = np.arange(5.0, 161.0, 5.0)


@pytest.fixture(scope="module")
def deck():
    return PLATE.modal_model(), PLATE.section_aero()


@pytest.fixture(scope="module")
def reference():
    return classical_flutter(PLATE)


@pytest.fixture(scope="module")
def pk_theodorsen(deck):
    mm, aero = deck
    fac = self_excited_factory("tabulated", mm, aero, derivatives=TheodorsenFlutterDerivatives())
    return pk_flutter(mm, fac, SPEEDS)


def _rfa(apparent_mass):
    with warnings.catch_warnings():
        # Without the apparent-mass term one lag of the Lh and Ma fits runs to the upper d
        # bound and stands in for the missing (iK)² term; the fit warns about it, by design.
        warnings.simplefilter("ignore", RuntimeWarning)
        return fit_rational(TheodorsenFlutterDerivatives(), n_lags=2, apparent_mass=apparent_mass)


def test_given_projected_theodorsen_derivatives_then_operator_is_theodorsens_forces(deck):
    # The aero package's Theodorsen derivatives, projected on the unit-span heave/pitch modes,
    # must be the independent Theodorsen forces in torchbuffet's frame (same closed forms,
    # different code): equal to round-off.
    mm, aero = deck
    w = np.linspace(0.05, 8.0, 17)
    for U in (10.0, 60.0, 140.0):
        op = self_excited_operator(
            "tabulated", mm, aero, U, derivatives=TheodorsenFlutterDerivatives()
        )
        ref = FlatPlateOperator(PLATE, U).transfer(w)
        np.testing.assert_allclose(op.transfer(w), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_given_flat_plate_deck_when_pk_then_matches_independent_determinant(
    pk_theodorsen, reference
):
    # Given Theodorsen's derivatives on the 2-mode deck, when the p-k driver sweeps U, then the
    # neutral point is the k-method root of the classical determinant. The issue asks for 0.5 %;
    # at a neutral root both solve det[-ω²M + K - Q(ω)] = 0, so they agree to the root-finding
    # tolerances (p-k: xtol 1e-9 on U, 1e-10 on ω; k-method: 1e-14 on k), here 1e-7.
    res = pk_theodorsen
    assert res.kind == "flutter" and res.critical_branch == 1  # torsional branch
    assert res.critical_speed == pytest.approx(reference.speed, rel=5e-3)
    assert res.critical_speed == pytest.approx(reference.speed, rel=1e-7)
    assert res.critical_frequency == pytest.approx(reference.frequency, rel=1e-7)


def test_given_flat_plate_deck_when_selberg_then_within_its_accuracy(pk_theodorsen):
    # Selberg's fit to flat-plate theory (a = x_α = 0) is quoted to a few per cent for
    # f_α/f_h >~ 1.5 and bridge-like mass ratios (here 2.5 and μ = 23): 3 %.
    assert PLATE.selberg_speed() == pytest.approx(pk_theodorsen.critical_speed, rel=0.03)


@pytest.mark.parametrize("apparent_mass", [False, True])
def test_given_rfa_of_theodorsen_when_state_space_then_equals_pk_on_same_fit(
    deck, reference, apparent_mass
):
    # Given the 2-lag rational fit of Theodorsen's derivatives (with and without Roger's
    # apparent mass), when the flutter speed is found from the eigenvalues of the RFA state
    # matrix and by p-k on the *same* fitted derivatives used as a frequency-domain operator,
    # then both agree: the issue asks for 1 %; at a neutral root p-k and the exact eigenvalue
    # solve the same equation, so they agree to the root-finding tolerances (1e-7).
    mm, aero = deck
    rfa = _rfa(apparent_mass)
    ss = state_space_flutter(mm, self_excited_factory("rational", mm, aero, rfa=rfa), SPEEDS)
    pk = pk_flutter(mm, self_excited_factory("tabulated", mm, aero, derivatives=rfa), SPEEDS)
    assert ss.critical_speed == pytest.approx(pk.critical_speed, rel=1e-2)
    assert ss.critical_speed == pytest.approx(pk.critical_speed, rel=1e-7)
    assert ss.critical_frequency == pytest.approx(pk.critical_frequency, rel=1e-6)
    # The fit itself departs from Theodorsen by at most ε (largest relative error of the fitted
    # Q over its K band, which contains the flutter K). Flutter needs a given aerodynamic force
    # ½ρU² Q, so to first order |δU/U| ≈ ½ |δQ/Q| <= ε/2; the bound ε keeps a factor 2 margin for
    # the second-order and coupling terms.
    err = max(t.q_max_rel_error for t in rfa.terms.values())
    assert abs(ss.critical_speed / reference.speed - 1) <= err


def test_rational_factory_fits_once_from_derivatives(deck):
    # A "rational" factory given derivatives fits the RFA once; the operators at two speeds
    # then share its lag coefficients d_k (λ_k = d_k U / B scales with U exactly).
    mm, aero = deck
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fac = self_excited_factory(
            "rational",
            mm,
            aero,
            derivatives=TheodorsenFlutterDerivatives(),
            fit_options={"n_lags": 2, "apparent_mass": True},
        )
    a, b = fac(20.0), fac(40.0)
    np.testing.assert_allclose(b.lag_rates, 2 * a.lag_rates, rtol=1e-14)


def test_modal_model_of_flat_plate_needs_uncoupled_inertia():
    with pytest.raises(ConfigurationError, match="x_alpha"):
        FlatPlateSection(x_alpha=0.1).modal_model()
    with pytest.raises(ConfigurationError, match="mid-chord"):
        FlatPlateSection(a=-0.2).section_aero()
    with pytest.raises(ConfigurationError, match="zeta"):
        classical_flutter(FlatPlateSection(zeta_h=0.01))
