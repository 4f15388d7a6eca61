"""3-D frame FE core against closed-form solutions (given / when / then).

Discretisation tolerances are derived from the known leading error terms of the elements:

* cubic Hermite beam with consistent mass: ω_h²/ω² = 1 + (kh)⁴/720 + O((kh)⁶), so the
  relative frequency error is (kh)⁴/1440 (k the wavenumber, h the element length);
* the consistent geometric stiffness of the same element: λ_h/λ = 1 + (kh)⁴/720;
* linear (axial, torsional) element with consistent mass: ω_h/ω = 1 + (kh)²/24.

Each test allows twice the leading term. Lumped-mass chains are compared with their exact
discrete dispersion relations instead (tolerance: round-off).
"""

from itertools import pairwise

import numpy as np
import pytest

from torchbuffet.errors import ConfigurationError, SingularStructureError
from torchbuffet.structure.fe import (
    BeamSection,
    MemberForces,
    StructureModel,
    TrussSection,
    buckling_analysis,
    ernst_modulus,
    modal_analysis,
    static_solve,
)

E, G = 2.1e11, 8.1e10
SEC = BeamSection(
    A=0.05, Iy=4e-3, Iz=9e-3, J=2e-3, E=E, G=G, mass_per_length=400.0, mass_inertia=25.0
)


def _beam_along_x(L, n, section=SEC, **kw):
    m = StructureModel()
    nodes = [m.add_node(x, 0.0, 0.0) for x in np.linspace(0.0, L, n + 1)]
    for a, b in pairwise(nodes):
        m.add_beam(a, b, section, **kw)
    return m, nodes


def _freqs_of_family(ms, component):
    """Frequencies of the modes whose largest nodal motion is in ``component``."""
    dom = np.argmax(np.abs(ms.shapes).max(axis=0), axis=0)
    return ms.frequencies[dom == component]


def test_given_simply_supported_beam_when_modes_then_bending_frequencies_in_both_planes():
    # given a 60 m simply supported beam with Iy != Iz, 24 elements
    L, n = 60.0, 24
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], ("ux", "uy", "uz", "rx"))
    m.add_support(nodes[-1], ("uy", "uz", "rx"))
    # when
    ms = modal_analysis(m, n_modes=10)
    # then f_n = n²π/(2L²) √(EI/m) for u_z (Iy) and u_y (Iz)
    h = L / n
    for comp, inertia in ((2, SEC.Iy), (1, SEC.Iz)):
        got = _freqs_of_family(ms, comp)[:3]
        k = np.arange(1, 4) * np.pi / L
        exact = k**2 / (2 * np.pi) * np.sqrt(E * inertia / SEC.mass_per_length)
        np.testing.assert_allclose(got, exact, rtol=2 * (k[-1] * h) ** 4 / 1440)
        assert np.all(got >= exact)  # consistent mass: frequencies converge from above


@pytest.mark.parametrize("plane, inertia", [(2, SEC.Iy), (1, SEC.Iz)])
def test_given_cantilever_when_modes_then_bending_frequencies_match_beta_l(plane, inertia):
    # given a 40 m cantilever clamped at x = 0, 20 elements
    L, n = 40.0, 20
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], "all")
    # when
    ms = modal_analysis(m, n_modes=12)
    # then f_n = (β_n L)² / (2π L²) √(EI/m)
    beta_l = np.array([1.875104069, 4.694091133, 7.854757438])
    exact = beta_l**2 / (2 * np.pi * L**2) * np.sqrt(E * inertia / SEC.mass_per_length)
    got = _freqs_of_family(ms, plane)[:3]
    k = beta_l[-1] / L
    np.testing.assert_allclose(got, exact, rtol=2 * (k * L / n) ** 4 / 1440)


def test_given_fixed_free_shaft_when_modes_then_st_venant_torsion_frequencies():
    # given a 30 m shaft clamped at x = 0 (bending suppressed so that torsion is isolated)
    L, n = 30.0, 30
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], "all")
    for k in nodes[1:]:
        m.add_support(k, ("ux", "uy", "uz", "ry", "rz"))
    # when
    ms = modal_analysis(m, n_modes=3)
    # then f_n = (2n−1)/(4L) √(GJ/I_m), consistent linear elements converge from above
    kk = (2 * np.arange(1, 4) - 1) * np.pi / (2 * L)
    exact = kk / (2 * np.pi) * np.sqrt(G * SEC.J / SEC.mass_inertia)
    np.testing.assert_allclose(ms.frequencies, exact, rtol=2 * (kk[-1] * L / n) ** 2 / 24)
    assert np.all(np.abs(ms.shapes[:, 3, :]).max(axis=0) > 0)


def test_given_lumped_torsion_chain_when_modes_then_exact_discrete_dispersion():
    # given lumped polar inertia (half at the free end): the exact discrete solution is
    # ω_n = (2c/h) sin(k_n h / 2), k_n = (2n−1)π/(2L), c = √(GJ/I_m)
    L, n = 12.0, 8
    m, nodes = _beam_along_x(L, n, mass="lumped")
    m.add_support(nodes[0], "all")
    for k in nodes[1:]:
        m.add_support(k, ("ux", "uy", "uz", "ry", "rz"))
    ms = modal_analysis(m, n_modes=4)
    h, c = L / n, np.sqrt(G * SEC.J / SEC.mass_inertia)
    kk = (2 * np.arange(1, 5) - 1) * np.pi / (2 * L)
    exact = 2 * c / h * np.sin(kk * h / 2) / (2 * np.pi)
    np.testing.assert_allclose(ms.frequencies, exact, rtol=1e-10)


def test_given_taut_string_of_trusses_when_prestressed_modes_then_string_frequencies():
    # given 16 trusses along x with tension T and lumped mass μ, ends fixed
    L, n, T, mu = 50.0, 16, 2.0e5, 12.0
    m = StructureModel()
    nodes = [m.add_node(x, 0.0, 0.0) for x in np.linspace(0, L, n + 1)]
    sec = TrussSection(A=1e-3, E=2e11, mass_per_length=mu)
    for a, b in pairwise(nodes):
        m.add_truss(a, b, sec, pretension=T)
    m.add_support(nodes[0], "all")
    m.add_support(nodes[-1], "all")
    for k in nodes[1:-1]:
        m.add_support(k, ("ux", "rx", "ry", "rz"))
    # when the transverse stiffness is the geometric one of the tension only
    forces = MemberForces(beam=np.zeros(0), truss=np.full(n, T))
    ms = modal_analysis(m, n_modes=6, forces=forces)
    # then pairs (y and z) at the exact lumped-chain frequencies 2√(T/(μh²)) sin(jπ/(2n))/(2π)
    j = np.repeat(np.arange(1, 4), 2)
    h = L / n
    discrete = 2 * np.sqrt(T / (mu * h**2)) * np.sin(j * np.pi / (2 * n)) / (2 * np.pi)
    np.testing.assert_allclose(ms.frequencies, discrete, rtol=1e-9)
    # and the continuum string f_j = j/(2L) √(T/μ) within the chain's (jπ/n)²/24
    string = j / (2 * L) * np.sqrt(T / mu)
    np.testing.assert_allclose(ms.frequencies, string, rtol=2 * (3 * np.pi / n) ** 2 / 24)


def test_given_pinned_column_when_buckling_then_euler_loads_in_both_planes():
    # given a pinned-pinned column under unit compression
    L, n = 8.0, 16
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], ("ux", "uy", "uz", "rx"))
    m.add_support(nodes[-1], ("uy", "uz"))
    forces = MemberForces(beam=-np.ones(n), truss=np.zeros(0))
    # when
    res = buckling_analysis(m, forces, n_modes=2)
    # then λ = π²EI/L² for the weak (Iy) and strong (Iz) planes
    exact = np.pi**2 * E * np.array([SEC.Iy, SEC.Iz]) / L**2
    np.testing.assert_allclose(res.load_factors, exact, rtol=2 * (np.pi / n) ** 4 / 720)


def test_given_compression_at_half_the_euler_load_when_modes_then_frequency_scales():
    # given a simply supported beam: its buckling and vibration modes coincide, so
    # ω²(N) = ω²(0) (1 − N/N_cr) exactly for the discrete model as well
    L, n = 20.0, 10
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], ("ux", "uy", "uz", "rx"))
    m.add_support(nodes[-1], ("uy", "uz", "rx"))
    unit = MemberForces(beam=-np.ones(n), truss=np.zeros(0))
    n_cr = buckling_analysis(m, unit, n_modes=1).load_factors[0]
    f0 = modal_analysis(m, n_modes=1).frequencies[0]
    half = MemberForces(beam=-0.5 * n_cr * np.ones(n), truss=np.zeros(0))
    f1 = modal_analysis(m, n_modes=1, forces=half).frequencies[0]
    assert f1 == pytest.approx(f0 * np.sqrt(0.5), rel=1e-8)


def test_given_cantilever_tip_loads_when_static_then_exact_deflections_and_sign_convention():
    # given a cantilever along +x; cubic Hermite elements are nodally exact for tip loads
    L, n = 10.0, 4
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], "all")
    P, T = 1.0e4, 2.0e3
    sol = static_solve(m, {nodes[-1]: [0.0, P, P, T, 0.0, 0.0]})
    u = sol.displacements[nodes[-1]]
    assert u[1] == pytest.approx(P * L**3 / (3 * E * SEC.Iz), rel=1e-12)
    assert u[2] == pytest.approx(P * L**3 / (3 * E * SEC.Iy), rel=1e-12)
    assert u[3] == pytest.approx(T * L / (G * SEC.J), rel=1e-12)
    # θ_z = +du_y/dx and θ_y = −du_z/dx (right-hand rule)
    assert u[5] == pytest.approx(P * L**2 / (2 * E * SEC.Iz), rel=1e-12)
    assert u[4] == pytest.approx(-P * L**2 / (2 * E * SEC.Iy), rel=1e-12)
    # and the reactions balance the loads (force and moment about the support)
    R = sol.reactions[nodes[0]]
    np.testing.assert_allclose(R[:3], [0.0, -P, -P], atol=1e-6)
    np.testing.assert_allclose(R[3:], [-T, P * L, -P * L], rtol=1e-10)


def test_given_offset_mass_on_rigid_link_when_modes_then_its_rotational_inertia_appears():
    # given a node with only θ_x free on a torsional spring k, and a point mass m at offset
    # r = (0, a, b) carried by a rigid link
    k, mass, a, b = 5.0e6, 800.0, 3.0, -4.0
    m = StructureModel()
    hub = m.add_node(0.0, 0.0, 0.0)
    arm = m.add_node(0.0, a, b)
    m.add_support(hub, ("ux", "uy", "uz", "ry", "rz"))
    m.add_spring(hub, "rx", k)
    m.add_mass(arm, mass)
    m.add_rigid_link(hub, arm)
    # when
    M_r = m.mass(reduced=True).toarray()
    # then the reduced mass of θ_x is m (a² + b²) and ω² = k / (m r²)
    assert M_r.shape == (1, 1)
    assert M_r[0, 0] == pytest.approx(mass * (a**2 + b**2), rel=1e-14)


def test_given_offset_mass_on_free_hub_when_reduced_then_rigid_body_mass_matrix():
    # given a free hub with an offset point mass: the reduced mass must be Rᵀ diag(m) R
    mass, r = 50.0, np.array([1.0, -2.0, 0.5])
    m = StructureModel()
    hub = m.add_node(0.0, 0.0, 0.0)
    arm = m.add_node(*r)
    m.add_mass(arm, mass)
    m.add_rigid_link(hub, arm)
    M_r = m.mass(reduced=True).toarray()
    R = np.eye(6)
    R[:3, 3:] = -np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    expected = R.T @ np.diag([mass] * 3 + [0] * 3) @ R
    np.testing.assert_allclose(M_r[:6, :6], expected, rtol=0, atol=1e-12)


def test_given_rigid_link_pendulum_when_modes_then_frequency_is_k_over_mr2():
    k, mass, a = 2.0e5, 300.0, 2.5
    m = StructureModel()
    hub = m.add_node(0.0, 0.0, 0.0)
    arm = m.add_node(0.0, a, 0.0)
    m.add_support(hub, ("ux", "uy", "uz", "ry", "rz"))
    m.add_spring(hub, "rx", k)
    m.add_mass(arm, mass)
    m.add_rigid_link(hub, arm)
    m.add_node(0.0, 0.0, 1.0)  # an unused node must be supported
    m.add_support(2, "all")
    ms = modal_analysis(m, n_modes=1)
    assert ms.frequencies[0] == pytest.approx(np.sqrt(k / (mass * a**2)) / (2 * np.pi), rel=1e-10)


def _frame():
    """A 3-D portal frame with inclined legs, a truss brace, springs, masses and a rigid link."""
    m = StructureModel(name="frame")
    base = [m.add_node(0, 0, 0), m.add_node(0, 8, 0), m.add_node(6, 0, 0), m.add_node(6, 8, 0)]
    top = [
        m.add_node(0.5, 1, 5),
        m.add_node(0.5, 7, 5),
        m.add_node(5.5, 1, 5.5),
        m.add_node(5.5, 7, 5.5),
    ]
    leg = BeamSection.from_material(A=0.04, Iy=3e-4, Iz=5e-4, J=4e-4, E=3e10, density=2500)
    for b_, t_ in zip(base, top):
        m.add_support(b_, "all")
        m.add_beam(b_, t_, leg, orientation=(1, 0, 0))
    for a_, b_ in ((0, 1), (2, 3), (0, 2), (1, 3)):
        m.add_beam(top[a_], top[b_], SEC)
    m.add_truss(base[0], top[3], TrussSection(A=5e-4, E=2e11, mass_per_length=4.0))
    m.add_mass(top[1], 2000.0, inertia=(100.0, 50.0, 80.0))
    m.add_spring(top[2], "uy", 3e6)
    off = m.add_node(3.0, 4.0, 7.0)
    m.add_mass(off, 1500.0)
    m.add_rigid_link(top[0], off)
    return m


def test_given_frame_when_modes_then_mass_normalised_and_orthogonal():
    m = _frame()
    ms = modal_analysis(m, n_modes=12)
    K, M = m.stiffness().toarray(), m.mass().toarray()
    phi = ms.reduced
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(12), atol=1e-10)
    kk = phi.T @ K @ phi
    np.testing.assert_allclose(np.diag(kk), ms.omega**2, rtol=1e-9)
    off = kk - np.diag(np.diag(kk))
    assert np.abs(off).max() < 1e-8 * ms.omega[-1] ** 2
    np.testing.assert_allclose(ms.generalised_masses, 1.0, rtol=1e-12)
    assert np.all(np.diff(ms.frequencies) >= 0)
    # the eigenvectors agree with a dense solve of the same reduced problem
    from scipy.linalg import eigh

    lam = eigh(K, M, eigvals_only=True, subset_by_index=[0, 11])
    np.testing.assert_allclose(ms.omega**2, lam, rtol=1e-9)


def test_given_frame_under_gravity_when_static_then_reactions_balance_the_weight():
    m = _frame()
    F = m.gravity_loads()
    sol = static_solve(m, F)
    # including the masses on the rigid link's slave and the truss
    assert sol.reactions[:, 2].sum() == pytest.approx(m.total_mass() * 9.81, rel=1e-10)
    # horizontally the supports balance the grounded spring's force −k u_y
    node, dof, k, _ = m.springs[0]
    spring = -k * sol.displacements[node, dof]
    assert abs(spring) > 1.0  # the brace makes the frame sway under gravity
    np.testing.assert_allclose(sol.reactions[:, :2].sum(axis=0), [0.0, -spring], atol=1e-6)


def test_given_f_max_when_modes_then_all_modes_below_are_returned():
    m = _frame()
    ref = modal_analysis(m, n_modes=20)
    f_max = 0.5 * (ref.frequencies[14] + ref.frequencies[15])
    got = modal_analysis(m, f_max=f_max)
    np.testing.assert_allclose(got.frequencies, ref.frequencies[:15], rtol=1e-9)


def test_given_chained_constraints_when_assembled_then_substitution_is_exact():
    # given a slave (θ_y) that is the mean of two nodes that are themselves rigid-link slaves
    m = StructureModel()
    a = m.add_node(0, 0, 0)
    b = m.add_node(0, 1, 0)
    c = m.add_node(0, -1, 0)
    d = m.add_node(0, 0, 2)
    m.add_rigid_link(a, b)
    m.add_rigid_link(a, c)
    m.add_constraint(d, "ry", [(b, "ry", 0.5), (c, "ry", 0.5)])
    T = m.assemble().T.toarray()
    # then d's θ_y follows a's θ_y with coefficient 1
    row = T[6 * d + 4]
    col_a_ry = list(m.assemble().reduced_dofs).index(6 * a + 4)
    assert row[col_a_ry] == pytest.approx(1.0)
    assert np.count_nonzero(row) == 1


def test_given_circular_constraints_when_assembled_then_error():
    m = StructureModel()
    a, b = m.add_node(0, 0, 0), m.add_node(1, 0, 0)
    m.add_constraint(a, "ux", [(b, "ux", 1.0)])
    m.add_constraint(b, "ux", [(a, "ux", 1.0)])
    with pytest.raises(ConfigurationError, match="circular"):
        m.assemble()


def test_given_beam_without_torsional_restraint_when_solved_then_error_names_the_dof():
    L, n = 10.0, 5
    m, nodes = _beam_along_x(L, n)
    m.add_support(nodes[0], ("ux", "uy", "uz"))
    m.add_support(nodes[-1], ("uy", "uz"))
    with pytest.raises(SingularStructureError, match="rx") as info:
        static_solve(m, {nodes[2]: [0, 0, -1e3, 0, 0, 0]})
    assert "node" in str(info.value)
    with pytest.raises(SingularStructureError, match="rx"):
        modal_analysis(m, n_modes=3)


def test_given_unconnected_node_when_solved_then_error_names_node_and_dofs():
    m, nodes = _beam_along_x(10.0, 2)
    m.add_support(nodes[0], "all")
    lone = m.add_node(3.0, 4.0, 5.0)
    with pytest.raises(SingularStructureError, match=f"node {lone} .*ux"):
        static_solve(m, {nodes[-1]: [0, 0, 1, 0, 0, 0]})


def test_given_invalid_properties_when_building_then_clear_errors():
    with pytest.raises(ConfigurationError, match=r"BeamSection.E \[Pa\]"):
        BeamSection(A=1, Iy=1, Iz=1, J=1, E=-1, G=1)
    with pytest.raises(ConfigurationError, match="Iy"):
        BeamSection(A=1, Iy=-1, Iz=1, J=1, E=1, G=1)
    with pytest.raises(ConfigurationError, match=r"TrussSection\.A"):
        TrussSection(A=0.0, E=1.0)
    m = StructureModel()
    a, b = m.add_node(0, 0, 0), m.add_node(0, 0, 0)
    with pytest.raises(ConfigurationError, match="length"):
        m.add_beam(a, b, SEC)
    c = m.add_node(1, 0, 0)
    with pytest.raises(ConfigurationError, match="not parallel"):
        m.add_beam(a, c, SEC, orientation=(2.0, 0.0, 0.0))
    with pytest.raises(ConfigurationError, match="node number"):
        m.add_beam(a, 99, SEC)
    with pytest.raises(ConfigurationError, match="DOF name"):
        m.add_support(a, ("uq",))
    with pytest.raises(ConfigurationError, match="consistent"):
        m.add_beam(a, c, SEC, mass="diagonal")


def test_ernst_modulus_closed_form_and_limits():
    E_, A_, w, lh = 1.95e11, 6e-3, 500.0, 300.0
    T = 4e6
    eq = ernst_modulus(E_, A_, T, w, lh)
    assert eq == pytest.approx(E_ / (1 + (w * lh) ** 2 * E_ * A_ / (12 * T**3)))
    assert ernst_modulus(E_, A_, 1e12, w, lh) == pytest.approx(E_, rel=1e-12)
    with pytest.raises(ConfigurationError, match="taut"):
        ernst_modulus(E_, A_, 0.0, w, lh)


def test_given_ernst_flag_when_prestressed_stiffness_then_axial_term_uses_equivalent_modulus():
    # given one inclined stay flagged for Ernst's modulus, both ends fixed but node j along e
    m = StructureModel()
    i = m.add_node(0.0, 0.0, 0.0)
    j = m.add_node(300.0, 0.0, 120.0)
    sec = TrussSection(A=6e-3, E=1.95e11, mass_per_length=50.0)
    m.add_truss(i, j, sec, ernst=True)
    m.add_support(i, "all")
    m.add_support(j, ("rx", "ry", "rz"))
    T = 3.0e6
    forces = MemberForces(beam=np.zeros(0), truss=np.array([T]))
    K = m.stiffness(forces).toarray()
    e = np.array([300.0, 0.0, 120.0]) / np.hypot(300.0, 120.0)
    L = np.hypot(300.0, 120.0)
    # then e·K·e = E_eq A / L (the geometric term N/L (I − e eᵀ) has no chord component)
    E_eq = ernst_modulus(sec.E, sec.A, T, 50.0 * 9.81, 300.0)
    assert e @ K @ e == pytest.approx(E_eq * sec.A / L, rel=1e-12)
    # and transverse to the chord only the tension stiffness N/L remains
    t = np.array([0.0, 1.0, 0.0])
    assert t @ K @ t == pytest.approx(T / L, rel=1e-12)
    # without forces (case 2) the plain modulus applies
    assert e @ m.stiffness().toarray() @ e == pytest.approx(sec.E * sec.A / L, rel=1e-12)


def test_given_lumped_rotational_inertia_on_spring_when_modes_then_k_over_i():
    m = StructureModel()
    n = m.add_node(0.0, 0.0, 0.0)
    m.add_support(n, ("ux", "uy", "uz", "rx", "ry"))
    m.add_spring(n, "rz", 4.0e6)
    m.add_mass(n, 10.0, inertia=(1.0, 2.0, 250.0))
    ms = modal_analysis(m, n_modes=1)
    assert ms.frequencies[0] == pytest.approx(np.sqrt(4.0e6 / 250.0) / (2 * np.pi), rel=1e-12)
