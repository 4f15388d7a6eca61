"""ModalModel: validation, modal matrices, damping, and pickle-free file round trips."""

import numpy as np
import pytest

from torchbuffet.errors import ConfigurationError, DataFormatError, ShapeError
from torchbuffet.structure.modal import (
    THESIS_RAYLEIGH,
    ModalModel,
    rayleigh_damping_ratios,
    tributary_lengths,
)


def _model(with_optional=True):
    rng = np.random.default_rng(0)
    n_pts, n_modes = 9, 4
    x = np.linspace(0.0, 800.0, n_pts)
    xyz = np.column_stack([x, np.zeros(n_pts), np.full(n_pts, 55.0)])
    extra = {}
    if with_optional:
        extra = dict(
            longitudinal=rng.normal(size=(n_pts, n_modes)),
            rotations=rng.normal(size=(n_pts, 2, n_modes)),
        )
    return ModalModel(
        frequencies=[0.222, 0.267, 0.415, 0.551],
        damping_ratios=[0.005, 0.005, 0.01, 0.01],
        shapes=rng.normal(size=(n_pts, 3, n_modes)),
        coordinates=xyz,
        generalised_masses=[1.0, 2.0, 3.0, 4.0],
        mode_types=("vertical", "lateral", "vertical", "torsional"),
        name="toy",
        metadata={"source": "test"},
        **extra,
    )


def test_tributary_lengths_sum_to_deck_length():
    x = np.array([0.0, 10.0, 30.0, 60.0])
    trib = tributary_lengths(x)
    np.testing.assert_allclose(trib, [5.0, 15.0, 25.0, 15.0])
    assert trib.sum() == pytest.approx(60.0)


def test_select_points_keeps_the_modes_and_the_deck_length():
    m = _model()
    sub = m.select_points([0, 3, 4, 8])
    np.testing.assert_array_equal(sub.shapes, m.shapes[[0, 3, 4, 8]])
    np.testing.assert_array_equal(sub.rotations, m.rotations[[0, 3, 4, 8]])
    np.testing.assert_array_equal(sub.frequencies, m.frequencies)
    np.testing.assert_array_equal(sub.generalised_masses, m.generalised_masses)
    np.testing.assert_allclose(sub.tributary_lengths, tributary_lengths(sub.x))
    assert sub.tributary_lengths.sum() == pytest.approx(m.tributary_lengths.sum())
    for bad in ([3, 1], [2, 2], []):
        with pytest.raises(ConfigurationError, match="points"):
            m.select_points(bad)


def test_modal_matrices_follow_generalised_masses():
    m = _model()
    w = 2 * np.pi * m.frequencies
    np.testing.assert_allclose(np.diag(m.stiffness_matrix), m.generalised_masses * w**2)
    np.testing.assert_allclose(
        np.diag(m.damping_matrix), 2 * m.damping_ratios * w * m.generalised_masses
    )
    assert m.phi_h.shape == (9, 4)
    assert not m.shapes.flags.writeable


def test_thesis_rayleigh_preset_gives_documented_ratios():
    # ERRATA 6: about 2.0 % at 0.222 Hz and 6.5 % at 0.75 Hz.
    z = rayleigh_damping_ratios(np.array([0.222, 0.75]), *THESIS_RAYLEIGH)
    np.testing.assert_allclose(z, [0.0198, 0.0647], atol=5e-4)
    m = _model().with_rayleigh(*THESIS_RAYLEIGH)
    assert m.metadata["damping"]["rayleigh_beta"] == THESIS_RAYLEIGH[1]


@pytest.mark.parametrize("with_optional", [True, False])
def test_npz_json_round_trip(tmp_path, with_optional):
    m = _model(with_optional)
    npz, js = m.save(tmp_path / "model")
    assert npz.is_file() and js.is_file()
    back = ModalModel.load(js)
    for name in (
        "frequencies",
        "damping_ratios",
        "shapes",
        "coordinates",
        "tributary_lengths",
        "generalised_masses",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name))
    if with_optional:
        np.testing.assert_array_equal(back.rotations, m.rotations)
        np.testing.assert_array_equal(back.longitudinal, m.longitudinal)
    else:
        assert back.rotations is None and back.longitudinal is None
    assert back.mode_types == m.mode_types and back.name == "toy"
    assert back.metadata["source"] == "test"


def test_csv_round_trip_for_other_fe_programs(tmp_path):
    m = _model()
    modes_csv, shapes_csv = m.to_csv(tmp_path)
    back = ModalModel.from_csv(modes_csv, shapes_csv, name="import")
    np.testing.assert_allclose(back.shapes, m.shapes, rtol=0, atol=0)
    np.testing.assert_allclose(back.rotations, m.rotations, rtol=0, atol=0)
    np.testing.assert_allclose(back.frequencies, m.frequencies, rtol=0, atol=0)
    np.testing.assert_allclose(back.tributary_lengths, m.tributary_lengths)
    assert back.mode_types == m.mode_types


def test_csv_import_rejects_missing_rows(tmp_path):
    m = _model(with_optional=False)
    modes_csv, shapes_csv = m.to_csv(tmp_path)
    lines = shapes_csv.read_text().splitlines()
    shapes_csv.write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(DataFormatError, match="rows"):
        ModalModel.from_csv(modes_csv, shapes_csv)


def test_invalid_models_are_rejected_with_clear_errors():
    m = _model(with_optional=False)
    with pytest.raises(ConfigurationError, match="frequencies"):
        ModalModel(
            frequencies=[-1, 1, 1, 1],
            damping_ratios=m.damping_ratios,
            shapes=m.shapes,
            coordinates=m.coordinates,
        )
    with pytest.raises(ShapeError, match="shapes"):
        ModalModel(
            frequencies=m.frequencies,
            damping_ratios=m.damping_ratios,
            shapes=m.shapes[:, :2],
            coordinates=m.coordinates,
        )
    with pytest.raises(ConfigurationError, match="mode_types"):
        ModalModel(
            frequencies=m.frequencies,
            damping_ratios=m.damping_ratios,
            shapes=m.shapes,
            coordinates=m.coordinates,
            mode_types=("bogus",) * 4,
        )
