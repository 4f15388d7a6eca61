"""Zero-displacement pretensions against statics (given / when / then)."""

from itertools import pairwise

import numpy as np
import pytest

from torchbuffet.errors import ShapeError
from torchbuffet.structure.fe import BeamSection, StructureModel, TrussSection
from torchbuffet.structure.prestress import zero_displacement_pretensions

L, W = 40.0, 2.0e4  # [m] span, [N/m] self-weight (mass 2.0e4 / 9.81 kg/m)


def _stayed_beam(n=8, mast_height=15.0, cable_mass=0.0):
    """A simply supported beam with one stay from a fixed mast top to mid-span."""
    m = StructureModel()
    nodes = [m.add_node(x, 0.0, 0.0) for x in np.linspace(0.0, L, n + 1)]
    sec = BeamSection(A=0.2, Iy=0.05, Iz=0.5, J=0.02, E=2.1e11, G=8.1e10, mass_per_length=W / 9.81)
    for a, b in pairwise(nodes):
        m.add_beam(a, b, sec)
    m.add_support(nodes[0], ("ux", "uy", "uz", "rx"))
    m.add_support(nodes[-1], ("uy", "uz", "rx"))
    top = m.add_node(0.0, 0.0, mast_height)
    m.add_support(top, "all")
    mid = nodes[n // 2]
    m.add_truss(top, mid, TrussSection(A=2e-3, E=1.95e11, mass_per_length=cable_mass))
    return m, mid, top


def test_given_stayed_beam_when_zero_deflection_at_anchor_then_stay_carries_the_propped_reaction():
    # given a simply supported beam (span L) with a massless stay at mid-span
    m, mid, top = _stayed_beam()
    # when the pretension nulls the mid-span deflection under self-weight
    eq = zero_displacement_pretensions(m, [(mid, "uz")])
    # then the beam is a two-span continuous beam: the stay's vertical component is the middle
    # reaction 5 W L / 8 (Hermite elements with consistent loads are nodally exact)
    xyz = m.coordinates
    sin_a = (xyz[top, 2] - xyz[mid, 2]) / np.linalg.norm(xyz[top] - xyz[mid])
    N = eq.forces.truss[0]
    assert N * sin_a == pytest.approx(5 * W * L / 8, rel=1e-9)
    assert abs(eq.residual[0]) < 1e-12 * abs(eq.dead_load_only[0])
    # and the reactions balance the weight
    assert eq.static.reactions[:, 2].sum() == pytest.approx(W * L, rel=1e-10)


def test_given_upward_load_when_only_a_push_could_null_it_then_tension_stays_at_its_bound():
    # given the same beam lifted by an upward load: nulling it needs a compressive stay
    m, mid, _ = _stayed_beam()
    lift = -3.0 * m.gravity_loads()
    # when tensions are bounded below by 0
    eq = zero_displacement_pretensions(m, [(mid, "uz")], loads=lift)
    # then the stay keeps N0 = 0 and the residual is the unbalanced deflection
    assert eq.pretensions[0] == pytest.approx(0.0, abs=1e-6)
    assert eq.active_bounds == 1
    assert eq.residual[0] == pytest.approx(eq.dead_load_only[0], rel=1e-9)


def test_given_grouped_stays_when_solved_then_each_group_shares_one_pretension():
    # given two symmetric stays forced into one group and two symmetric targets
    m = StructureModel()
    nodes = [m.add_node(x, 0.0, 0.0) for x in np.linspace(0.0, L, 9)]
    sec = BeamSection(A=0.2, Iy=0.05, Iz=0.5, J=0.02, E=2.1e11, G=8.1e10, mass_per_length=W / 9.81)
    for a, b in pairwise(nodes):
        m.add_beam(a, b, sec)
    m.add_support(nodes[0], ("ux", "uy", "uz", "rx"))
    m.add_support(nodes[-1], ("uy", "uz", "rx"))
    top = m.add_node(L / 2, 0.0, 20.0)
    m.add_support(top, "all")
    for k in (2, 6):
        m.add_truss(top, nodes[k], TrussSection(A=2e-3, E=1.95e11))
    eq = zero_displacement_pretensions(m, [(nodes[2], "uz"), (nodes[6], "uz")], groups=[0, 0])
    assert eq.pretensions[0] == pytest.approx(eq.pretensions[1], rel=1e-12)
    # the one unknown cannot null both targets exactly: the beam's axial shortening (fixed
    # at x = 0 only) breaks the symmetry; the least-squares residual is antisymmetric and
    # of the order of the cable-force change it causes, far below the dead-load deflection
    assert eq.residual[0] == pytest.approx(-eq.residual[1], rel=1e-3)
    assert np.abs(eq.residual).max() < 1e-3 * np.abs(eq.dead_load_only).max()


def test_given_bad_penalty_shape_when_solved_then_error():
    m, mid, _ = _stayed_beam()
    with pytest.raises(ShapeError, match="penalty"):
        zero_displacement_pretensions(m, [(mid, "uz")], penalty=np.ones((1, 3)))
