"""The Qingzhou preset: published data, load points, equilibrium, Table 6.3 targets."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from torchbuffet.structure.bridges import qingzhou as q
from torchbuffet.structure.modal import THESIS_RAYLEIGH, rayleigh_damping_ratios

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bridge():
    return q.qingzhou_fe_model()


@pytest.fixture(scope="module")
def modes1(bridge):
    return bridge.modes(1, n_modes=30)


@pytest.fixture(scope="module")
def modes2(bridge):
    return bridge.modes(2, n_modes=30)


def test_published_geometry_and_cable_data():
    assert q.DECK_LENGTH == pytest.approx(1186.34)
    assert q.PIER_X[2] == pytest.approx(41.13 + 250.0)
    assert q.TOWER_X[1] - q.TOWER_X[0] == pytest.approx(605.0)
    groups = q.cable_groups()
    assert len(groups) == 42
    # Table 6.1 rows, and the stated assumption for S14–S19
    assert groups["C1"].area == pytest.approx(37.80e-4) and groups["C21"].strands == 85
    assert groups["S20"].mass_per_length == pytest.approx(103.23)
    assert [groups[f"S{k}"].group for k in range(14, 20)] == [6, 6, 6, 6, 7, 7]
    rows = q.table63()
    assert len(rows) == 14 and rows[1]["case1_hz"] == 0.266
    assert [r["category"] for r in rows].count("vertical") == 7


def test_given_model_then_load_points_and_node_sets_follow_the_contract(bridge):
    m = bridge.model
    xyz = m.coordinates[bridge.load_nodes]
    np.testing.assert_allclose(xyz[:, 0], np.linspace(0.0, 1186.34, 87), atol=1e-9)
    np.testing.assert_array_equal(xyz[:, 1:], np.tile([0.0, 55.0], (87, 1)))
    # point 44 (index 43) at mid-span and point 33 (index 32) near the main-span quarter point
    main_mid = 0.5 * (q.TOWER_X[0] + q.TOWER_X[1])
    assert abs(xyz[43, 0] - main_mid) < 0.5
    assert abs(xyz[32, 0] - (q.TOWER_X[0] + 605.0 / 4)) < 1.0
    assert m.n_trusses == 168 and len(set(bridge.cable_names)) == 168
    assert np.bincount(bridge.cable_group)[1:].sum() == 168
    # 21 stays per fan, 4 fans per tower
    fans = {n.rsplit("-", 1)[0][:4] + n[-1] for n in bridge.cable_names}
    assert len(fans) == 8


def test_given_dead_load_when_equilibrium_then_small_residual_and_taut_stays(bridge):
    eq = bridge.equilibrium
    # the stays remove more than 99.7 % of the 3.7 m dead-load deflection at the anchorages
    assert eq.max_residual < 3e-3 * np.abs(eq.dead_load_only).max()
    assert np.all(eq.pretensions > 0)
    stress = eq.forces.truss / np.array([t.section.A for t in bridge.model.trusses])
    assert stress.min() > 0.1 * 1860e6 and stress.max() < 0.5 * 1860e6
    # equilibrium: the supports carry the whole weight
    weight = bridge.model.total_mass() * 9.81
    assert eq.static.reactions[:, 2].sum() == pytest.approx(weight, rel=1e-9)
    # and the deck is in compression next to the towers
    deck_beams = [k for k, b in enumerate(bridge.model.beams) if b.group == "deck"]
    assert eq.forces.beam[deck_beams].min() < -5e7


def test_given_case1_modes_then_first_vertical_lateral_torsional_within_3_percent(modes1):
    tc = q.table63_comparison(modes1)
    for desc in ("1st vertical", "1st lateral", "1st torsion"):
        r = tc.row(desc)
        assert r["type_match"], r
        assert abs(r["rel_error"]) <= 0.03, r
    assert tc.within(0.10) >= 10


def test_given_case1_modes_then_the_calibrated_target_modes_are_classified_with_margin(modes1):
    # the calibration keeps the hybrid tower/torsion modes away from the 0.5 threshold
    share = modes1.classification.fractions[:, 4]
    assert share[modes1.first("torsional")] <= 0.4
    assert share[modes1.first("tower")] >= 0.6
    lat = modes1.first("lateral")
    assert modes1.classification.fractions[lat, 1] > 0.9


def test_given_case2_modes_then_the_comparison_is_complete(modes2):
    tc = q.table63_comparison(modes2)
    assert tc.case == 2 and len(tc.rows) == 14
    assert "without" in tc.summary()
    # the elastic model (no K_G) is stiffer than the prestressed one in vertical bending
    assert tc.row("1st vertical")["model_hz"] > 0.2


def test_given_modal_model_then_engine_contract(bridge):
    mm = q.qingzhou_modal_model(case=1, n_modes=12, bridge=bridge)
    assert mm.shapes.shape == (87, 3, 12)
    assert mm.rotations.shape == (87, 2, 12) and mm.longitudinal.shape == (87, 12)
    np.testing.assert_allclose(mm.generalised_masses, 1.0, rtol=1e-10)
    np.testing.assert_allclose(mm.damping_ratios, 0.005)
    np.testing.assert_allclose(mm.tributary_lengths.sum(), 1186.34)
    assert mm.metadata["case"] == 1 and mm.mode_types[0] == "vertical"
    # the same through ModalModel.from_fe(bridge, case=1)
    from torchbuffet.structure.modal import ModalModel

    direct = ModalModel.from_fe(bridge, n_modes=12, case=1)
    np.testing.assert_array_equal(direct.frequencies, mm.frequencies)
    np.testing.assert_array_equal(direct.shapes, mm.shapes)
    assert direct.mode_types == mm.mode_types and direct.metadata["case"] == 1
    th = q.qingzhou_modal_model(case=1, n_modes=12, bridge=bridge, rayleigh="thesis")
    np.testing.assert_allclose(
        th.damping_ratios, rayleigh_damping_ratios(th.frequencies, *THESIS_RAYLEIGH)
    )
    # θ_z = du_y/dx at the deck: compare with central differences of u_y between load points
    lat = mm.mode_types.index("lateral")
    x, p = mm.x, mm.phi_p[:, lat]
    fd = np.gradient(p, x)
    mid = slice(30, 57)
    np.testing.assert_allclose(mm.rotations[mid, 1, lat], fd[mid], atol=0.05 * np.abs(fd).max())


def test_given_case_2_then_elastic_modes_are_stiffer_in_vertical_bending(bridge, modes1, modes2):
    f1 = modes1.modes.frequencies[modes1.first("vertical")]
    f2 = modes2.modes.frequencies[modes2.first("vertical")]
    # the deck and towers are compressed at equilibrium: K_G softens vertical bending
    assert f2 > f1
    with pytest.raises(ValueError, match="case"):
        bridge.forces(3)


def test_given_wind_like_load_when_static_response_then_increment_about_equilibrium(bridge):
    F = np.zeros((bridge.model.n_nodes, 6))
    F[bridge.load_nodes, 1] = 1.0e4  # 10 kN per load point, downwind
    sol = bridge.static_response(F, case=1)
    assert sol.displacements[bridge.load_nodes, 1].max() > 0
    # the supports take the load (round-off of the solve: eps × cond(K) ~ 1e-16 × 1e8)
    assert sol.reactions[:, 1].sum() == pytest.approx(-87 * 1.0e4, rel=1e-7)


def test_deck_derivation_is_documented(bridge):
    d = bridge.deck
    text = d.summary()
    assert "C60 slab" in text and "warping" in text
    assert d.section.mass_per_length == pytest.approx(sum(r["mass"] for r in d.rows))
    assert 8.0 < d.radius_of_gyration < 12.0


@pytest.mark.slow
def test_calibration_reproduces_the_stored_constants():
    res = q.calibrate_qingzhou()
    for name in ("non_structural_mass", "lateral_factor", "inertia_factor", "tower_factor"):
        assert getattr(res.parameters, name) == pytest.approx(getattr(q.CALIBRATED, name), rel=1e-6)


def test_bench_quick_mode_runs(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "bench_structure.py"),
            "--quick",
            "--json",
            str(out),
        ],
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "PATH": ""},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    import json

    rep = json.loads(out.read_text())
    for key in (
        "build_seconds",
        "prestress_seconds",
        "modal_seconds",
        "modes",
        "table63",
        "fe_json",
        "modal_model",
    ):
        assert key in rep
    assert len(rep["table63"]["case1"]) == 14 and len(rep["table63"]["case2"]) == 14
    assert Path(rep["fe_json"]).is_file()
