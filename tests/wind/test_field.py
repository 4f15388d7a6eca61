"""WindField: presets, arbitrary points, cross-spectra (4.8) and boundary checks."""

import numpy as np
import pytest

from torchbuffet.errors import ConfigurationError, ShapeError, UnknownNameError
from torchbuffet.wind import LogProfile, PowerProfile, WindField


def test_given_qingzhou_preset_when_built_then_section_6_3_geometry_and_levels():
    wind = WindField.qingzhou()
    assert wind.n_pts == 87
    assert wind.points[0, 0] == 0.0 and wind.points[-1, 0] == pytest.approx(1186.34)
    assert np.allclose(wind.points[:, 1], 0.0) and np.allclose(wind.points[:, 2], 55.0)
    assert np.allclose(wind.mean_speed, 42.0)
    u_star = 0.4 * 42.0 / np.log(5500)
    assert np.allclose(wind.sigma("u"), np.sqrt(6) * u_star)  # consistent K (ERRATA 7)
    # ERRATA 2: σ_w² = 3.36 ∫ dx/(1 + 10 x^(5/3)) u*² = 3.36·10^(−3/5)·(0.6π)/sin(0.6π) u*²
    c = 3.36 * 10**-0.6 * 0.6 * np.pi / np.sin(0.6 * np.pi)
    assert c == pytest.approx(1.673, abs=1e-3)
    assert np.allclose(wind.sigma("w"), np.sqrt(c) * u_star, rtol=1e-12)
    assert WindField.qingzhou(K="matlab").spectra["u"].K == 0.00215
    assert WindField.qingzhou(w_spectrum="panofsky_printed").spectra["w"].form == "printed"
    # mid-span and quarter-span of the thesis's numbering: points 44 and 33 (1-based)
    assert wind.points[43, 0] == pytest.approx(1186.34 / 2)
    assert wind.points[32, 0] == pytest.approx(1186.34 * 32 / 86)
    assert "ERRATA 7" in wind.notes and "Qingzhou" in wind.summary()


def test_given_cross_spectrum_when_built_then_4_8_with_auto_spectra_on_the_diagonal():
    wind = WindField.qingzhou(n_pts=5)
    f = np.array([0.0, 0.05, 0.5])
    S = wind.cross_spectrum("u", f)
    auto = wind.spectrum("u", f)
    assert np.allclose(np.diagonal(S, axis1=1, axis2=2), auto)
    coh = wind.coherence("u", f)
    assert np.allclose(S, np.sqrt(auto[:, :, None] * auto[:, None, :]) * coh)
    assert np.allclose(S, np.swapaxes(S, 1, 2))


def test_given_points_at_several_heights_when_field_then_speeds_follow_profile_and_ar_runs():
    # A field built at arbitrary points (as the coupled simulation does at a ModalModel's
    # coordinates): mean speeds from the profile, Δz enters the coherence through Cz.
    pts = np.array([[0.0, 0.0, 30.0], [15.0, 0.0, 45.0], [30.0, 2.0, 60.0]])
    prof = LogProfile(z0=0.05, U_ref=30.0, z_ref=10.0)
    wind = WindField.from_points(pts, profile=prof, u_spectrum="kaimal", w_spectrum="kaimal")
    assert np.allclose(wind.mean_speed, prof.speed(pts[:, 2]))
    c = 2 * np.sqrt((8 * 15.0) ** 2 + (10 * 15.0) ** 2) / (wind.mean_speed[0] + wind.mean_speed[1])
    assert wind.coherence("u", [0.2])[0, 0, 1] == pytest.approx(np.exp(-0.2 * c))
    model = wind.fit_ar("w", 0.1, 3)
    assert model.simulate(2, 20, seed=0).shape == (20, 2, 3)
    moved = WindField.qingzhou().with_points(pts)
    assert np.allclose(moved.mean_speed, WindField.qingzhou().profile.speed(pts[:, 2]))
    pw = WindField.from_points(pts, profile=PowerProfile.from_roughness(0.05, 30.0))
    assert pw.mean_speed[0] < pw.mean_speed[2]


@pytest.mark.parametrize(
    "kwargs, error",
    [
        ({"points": np.zeros((3, 2))}, ShapeError),
        ({"points": np.array([[0.0, 0.0, -1.0]])}, ConfigurationError),
        ({"mean_speed": np.array([-5.0])}, ConfigurationError),
        ({"mean_speed": np.array([np.nan])}, ConfigurationError),
        ({"spectra": {"q": None}, "coherences": {"q": None}}, ConfigurationError),
    ],
)
def test_given_bad_field_inputs_when_constructed_then_clear_error(kwargs, error):
    base = WindField.qingzhou(n_pts=1)
    args = {
        "points": np.array([[0.0, 0.0, 55.0]]),
        "mean_speed": np.array([42.0]),
        "spectra": dict(base.spectra),
        "coherences": dict(base.coherences),
    }
    args.update(kwargs)
    with pytest.raises(error, match="expected"):
        WindField(**args)


def test_given_bad_names_or_heights_when_from_points_then_errors():
    prof = LogProfile(z0=0.3, U_ref=30.0)
    with pytest.raises(UnknownNameError, match="'davenport'"):
        WindField.from_points([[0, 0, 50.0]], profile=prof, u_spectrum="harris")
    with pytest.raises(ConfigurationError, match="z - z_d > z0"):
        WindField.from_points([[0, 0, 0.2]], profile=prof)  # z <= z0
    with pytest.raises(ConfigurationError, match="component"):
        WindField.qingzhou(n_pts=2).spectrum("v", [0.1])
    with pytest.raises(ConfigurationError, match="n_lags"):
        WindField.qingzhou(n_pts=2).covariance("u", 0.1, -1)


def test_given_field_and_simulator_when_pickled_then_round_trip():
    # Sweeps may ship these objects to worker processes.
    import pickle

    from torchbuffet.wind import WindSimulator

    wind = WindField.qingzhou(n_pts=3)
    sim = WindSimulator.from_field(wind, 0.1, order=2)
    wind2, sim2 = pickle.loads(pickle.dumps((wind, sim)))
    assert np.allclose(wind2.cross_spectrum("u", [0.1]), wind.cross_spectrum("u", [0.1]))
    a = sim.simulate(2, 10, seed=3)[0]
    b = sim2.simulate(2, 10, seed=3)[0]
    assert np.allclose(a.numpy(), b.numpy())
