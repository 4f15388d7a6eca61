"""Mode classification, the neutral JSON export and ModalModel.from_fe (given / when / then)."""

import json
from itertools import pairwise

import numpy as np
import pytest

from torchbuffet.errors import ConfigurationError, DataFormatError, SingularStructureError
from torchbuffet.structure.classify import classify_modes
from torchbuffet.structure.fe import (
    BeamSection,
    MemberForces,
    StructureModel,
    TrussSection,
    modal_analysis,
    static_solve,
)
from torchbuffet.structure.fe_json import SCHEMA, export_fe_json, load_fe_json
from torchbuffet.structure.modal import ModalModel

L = 200.0
DECK = BeamSection(
    A=1.0, Iy=0.8, Iz=12.0, J=0.05, E=2.1e11, G=8.1e10, mass_per_length=2.0e4, mass_inertia=1.6e6
)


def _deck(n=20, eccentric=0.0, with_tower=False):
    """A simply supported spine (x from 0 to L, z = 50 m), optionally with an eccentric mass."""
    m = StructureModel(name="toy")
    xs = np.linspace(0.0, L, n + 1)
    spine = [m.add_node(x, 0.0, 50.0, group="deck") for x in xs]
    for a, b in pairwise(spine):
        m.add_beam(a, b, DECK, group="deck")
    m.add_support(spine[0], ("ux", "uy", "uz", "rx"))
    m.add_support(spine[-1], ("uy", "uz", "rx"))
    m.add_to_group("load_points", spine[::2])
    if eccentric:
        for s in spine[1:-1]:
            e = m.add_node(m.coordinates[s, 0], eccentric, 50.0)
            m.add_mass(e, 0.5 * DECK.mass_per_length * L / n)
            m.add_rigid_link(s, e)
    if with_tower:
        base = m.add_node(L / 2, 40.0, 0.0, group="tower")
        top = m.add_node(L / 2, 40.0, 60.0, group="tower")
        m.add_support(base, "all")
        col = BeamSection.from_material(A=2.0, Iy=0.5, Iz=0.5, J=1.0, E=3e10, density=2500)
        m.add_beam(base, top, col, orientation=(1, 0, 0))
        m.add_mass(top, 5.0e5)
    return m, spine


def test_given_symmetric_spine_when_classified_then_pure_types_at_analytic_frequencies():
    m, spine = _deck()
    ms = modal_analysis(m, n_modes=6)
    cls = classify_modes(m, ms, deck_nodes=spine)
    # analytic first frequencies of the three families of a simply supported spine
    f_v = np.pi / (2 * L**2) * np.sqrt(DECK.E * DECK.Iy / DECK.mass_per_length)
    f_l = np.pi / (2 * L**2) * np.sqrt(DECK.E * DECK.Iz / DECK.mass_per_length)
    f_t = 1 / (2 * L) * np.sqrt(DECK.G * DECK.J / DECK.mass_inertia)
    # tolerance: twice the torsional element error (kh)²/24 with kh = π/20 (bending is tighter)
    tol = 2 * (np.pi / 20) ** 2 / 24
    for f, kind in ((f_v, "vertical"), (f_l, "lateral"), (f_t, "torsional")):
        n = int(np.argmin(np.abs(ms.frequencies - f)))
        assert ms.frequencies[n] == pytest.approx(f, rel=tol)
        assert cls.types[n] == kind
    np.testing.assert_allclose(cls.fractions[:, 1:4].sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(cls.fractions[:, 4] == 0.0)


def test_given_eccentric_mass_when_classified_then_heave_and_torsion_couple():
    # given half the deck mass on rigid links at y = 12 m (the mass centre is off the spine)
    m, spine = _deck(eccentric=12.0)
    ms = modal_analysis(m, n_modes=8)
    cls = classify_modes(m, ms, deck_nodes=spine)
    # then modes mixing h and θ appear, and their θ share counts the offset mass' m e²
    mixed = (cls.fractions[:, 2] > 0.25) & (cls.fractions[:, 3] > 0.25)
    assert mixed.any()
    assert all(cls.types[n] == "coupled" for n in np.flatnonzero(mixed))


def test_given_tower_group_when_its_mode_is_alone_then_it_is_a_tower_mode():
    m, spine = _deck(with_tower=True)
    ms = modal_analysis(m, n_modes=6)
    cls = classify_modes(m, ms, deck_nodes=spine, tower_nodes=m.group("tower"))
    # the free-standing column with a 500 t head mass sways far below the deck modes
    assert cls.types[0] == "tower" and cls.fractions[0, 4] == pytest.approx(1.0)
    with pytest.raises(ConfigurationError, match="threshold"):
        classify_modes(m, ms, deck_nodes=spine, threshold=0.3)


def _frame_with_everything():
    m, spine = _deck(eccentric=5.0, with_tower=True)
    a = m.add_node(L / 2, 0.0, 80.0)
    m.add_support(a, "all")
    m.add_truss(a, spine[5], TrussSection(A=3e-3, E=1.95e11, mass_per_length=25.0), pretension=2e6)
    m.add_spring(spine[0], "ux", 1e7)
    m.add_constraint(spine[3], "ry", [(spine[2], "ry", 0.5), (spine[4], "ry", 0.5)])
    m.metadata["note"] = "test"
    return m, spine


def test_given_model_when_exported_and_reimported_then_matrices_and_modes_are_identical(tmp_path):
    # given a model with beams, trusses, masses, springs, supports, links and a prestress
    m, _ = _frame_with_everything()
    st = static_solve(m, m.gravity_loads())
    path = export_fe_json(m, tmp_path / "model.json", prestress=st.forces)
    # when
    back = load_fe_json(path)
    # then the rebuilt matrices are identical and so are the prestressed modes
    b = back.model
    for x, y in ((m.stiffness(st.forces), b.stiffness(back.prestress)), (m.mass(), b.mass())):
        assert (x != y).nnz == 0
    f0 = modal_analysis(m, n_modes=5, forces=st.forces).frequencies
    f1 = modal_analysis(b, n_modes=5, forces=back.prestress).frequencies
    np.testing.assert_array_equal(f0, f1)
    np.testing.assert_array_equal(b.pretensions, m.pretensions)
    assert back.metadata["note"] == "test"


def test_given_exported_file_then_schema_keys_and_local_axes_are_documented_values(tmp_path):
    m, _ = _frame_with_everything()
    doc = json.loads(export_fe_json(m, tmp_path / "m.json").read_text())
    assert doc["schema"] == SCHEMA
    assert doc["dof_order"] == ["ux", "uy", "uz", "rx", "ry", "rz"]
    assert len(doc["nodes"]) == m.n_nodes and len(doc["beams"]) == m.n_beams
    assert {"A", "Iy", "Iz", "J", "E", "G", "mass_per_length", "mass_inertia", "Ip"} <= set(
        doc["beam_sections"][0]
    )
    deck_beam = doc["beams"][0]
    np.testing.assert_allclose([deck_beam["local_axes"][k] for k in "xyz"], np.eye(3), atol=1e-15)
    column = next(b for b in doc["beams"] if b["orientation"] == [1.0, 0.0, 0.0])
    np.testing.assert_allclose(column["local_axes"]["z"], [1, 0, 0], atol=1e-15)
    assert doc["prestress"] is None
    assert doc["trusses"][0]["pretension"] == 2e6
    kinds = {"supports", "rigid_links", "constraints", "springs", "masses", "node_groups"}
    assert kinds <= set(doc)


def test_given_wrong_schema_when_loading_then_data_format_error(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"schema": "other/1"}))
    with pytest.raises(DataFormatError, match="schema"):
        load_fe_json(p)
    with pytest.raises(DataFormatError, match="existing"):
        load_fe_json(tmp_path / "missing.json")


def test_given_spine_when_from_fe_then_shapes_rotations_and_round_trip(tmp_path):
    # given a simply supported spine
    m, _ = _deck(n=40)
    # when
    mm = ModalModel.from_fe(m, n_modes=6, damping=0.01, name="toy")
    # then the load points are the group, sorted by x, and the modes are mass-normalised
    assert mm.n_pts == 21 and np.all(np.diff(mm.x) > 0)
    np.testing.assert_allclose(mm.generalised_masses, 1.0, rtol=1e-12)
    assert set(mm.mode_types) <= {"vertical", "lateral", "torsional"}
    # θ_z = du_y/dx and θ_y = −du_z/dx: for sin(πx/L) shapes the nodal rotations are the
    # analytic derivatives of the nodal amplitudes (Hermite nodal values, error O((kh)⁴))
    x = mm.x
    for n in range(mm.n_modes):
        if (
            mm.mode_types[n] == "vertical"
            and np.abs(np.diff(np.sign(mm.phi_h[1:-1, n]))).sum() == 0
        ):
            amp = mm.phi_h[mm.n_pts // 2, n]
            np.testing.assert_allclose(
                mm.rotations[:, 0, n],
                -amp * np.pi / L * np.cos(np.pi * x / L),
                atol=1e-4 * abs(amp) * np.pi / L,
            )
        if mm.mode_types[n] == "lateral" and np.abs(np.diff(np.sign(mm.phi_p[1:-1, n]))).sum() == 0:
            amp = mm.phi_p[mm.n_pts // 2, n]
            np.testing.assert_allclose(
                mm.rotations[:, 1, n],
                amp * np.pi / L * np.cos(np.pi * x / L),
                atol=1e-4 * abs(amp) * np.pi / L,
            )
    assert np.abs(mm.longitudinal).max() < 1e-12  # no axial motion in bending/torsion modes
    # and a save/load round trip keeps everything
    mm.save(tmp_path / "toy")
    back = ModalModel.load(tmp_path / "toy.json")
    np.testing.assert_array_equal(back.shapes, mm.shapes)
    np.testing.assert_array_equal(back.rotations, mm.rotations)
    np.testing.assert_array_equal(back.longitudinal, mm.longitudinal)
    assert back.mode_types == mm.mode_types
    assert back.metadata["fe_load_nodes"] == mm.metadata["fe_load_nodes"]
    # and the CSV exchange as well
    modes_csv, shapes_csv = mm.to_csv(tmp_path / "csv")
    again = ModalModel.from_csv(modes_csv, shapes_csv)
    np.testing.assert_allclose(again.rotations, mm.rotations, rtol=0, atol=0)


def test_given_prestress_when_from_fe_then_modes_of_k_plus_kg():
    m, _ = _deck()
    # a compression of a quarter of the vertical Euler load π² E Iy / L² lowers the frequencies
    n_cr = np.pi**2 * DECK.E * DECK.Iy / L**2
    comp = MemberForces(beam=np.full(m.n_beams, -0.25 * n_cr), truss=np.zeros(0))
    plain = ModalModel.from_fe(m, n_modes=3)
    pre = ModalModel.from_fe(m, n_modes=3, prestress=comp)
    assert np.all(pre.frequencies < plain.frequencies)
    # beyond the Euler load the prestressed state is unstable, which is reported as such
    over = MemberForces(beam=np.full(m.n_beams, -1.2 * n_cr), truss=np.zeros(0))
    with pytest.raises(SingularStructureError, match="buckling"):
        ModalModel.from_fe(m, n_modes=3, prestress=over)
    with pytest.raises(ConfigurationError, match="load_nodes"):
        ModalModel.from_fe(StructureModel(), n_modes=1)
    with pytest.raises(ConfigurationError, match="prestress"):
        ModalModel.from_fe(m, n_modes=1, prestress="case 1")
