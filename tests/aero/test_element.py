"""Consistent element aeroelastic matrices (Eqs. 5.6-5.11, ERRATA 14) and their modal projection."""

import numpy as np
import pytest

from torchbuffet.aero.element import (
    assemble,
    element_aeroelastic_matrices,
    element_matrix,
    modal_dof_shapes,
    pair_projections,
    shape_functions,
)
from torchbuffet.aero.section import SectionAero, quasi_steady_matrices
from torchbuffet.errors import ConfigurationError

from .synthetic import DEFAULT_MODES, exact_projections, sine_deck


def test_shape_functions_interpolate_nodes_and_slopes():
    # Given the DOF order (u_x, u_y, u_z, θ_x, θ_y, θ_z), then at ξ = 0, 1 the fields equal the
    # nodal values, and the slopes obey θ_z = dv/dx, θ_y = -dw/dx (checked by finite differences).
    L = 7.0
    n = shape_functions([0.0, 1.0], L)
    for node, xi in ((0, 0), (1, 1)):
        for field, dof in ((0, 1), (1, 2), (2, 3)):
            e = np.zeros(12)
            e[6 * node + dof] = 1.0
            assert n[xi, field] @ e == pytest.approx(1.0)
    eps = 1e-6
    for node, xi0 in ((0, 0.0), (1, 1.0)):
        xs = np.array([xi0 - eps, xi0 + eps]).clip(0, 1)
        dn = (shape_functions(xs[1:], L) - shape_functions(xs[:1], L))[0] / ((xs[1] - xs[0]) * L)
        tz, ty = np.zeros(12), np.zeros(12)
        tz[6 * node + 5] = 1.0
        ty[6 * node + 4] = 1.0
        assert dn[0] @ tz == pytest.approx(1.0, rel=1e-5)  # dv/dx from θ_z
        assert dn[1] @ ty == pytest.approx(-1.0, rel=1e-5)  # dw/dx = -θ_y


@pytest.mark.parametrize("L", [0.3, 5.0, 17.5])
def test_closed_form_equals_gauss_integration(L):
    # Given a random section matrix, when Nᵀ P N is integrated by 5-point Gauss-Legendre (exact
    # for the degree-6 polynomial products), then it equals the closed form to round-off.
    rng = np.random.default_rng(int(L * 10))
    P = rng.normal(size=(3, 3))
    xg, wg = np.polynomial.legendre.leggauss(5)
    xi = (xg + 1) / 2
    n = shape_functions(xi, L)
    gauss = np.einsum("q,qra,rs,qsb->ab", wg * L / 2, n, P, n)
    np.testing.assert_allclose(
        element_matrix(P, L), gauss, rtol=1e-12, atol=1e-12 * np.abs(gauss).max()
    )


def test_element_matrices_of_the_quasi_steady_forces():
    s = SectionAero.qingzhou()
    U, L = 40.0, 13.0
    k_e, c_e = element_aeroelastic_matrices(s, U, L)
    k_se, c_se = quasi_steady_matrices(s, U)
    # two entries of Appendix 1's pattern, from the closed forms: K_ae[u_z,i, θ_x,i] = 7L/20 P_zθ
    # and C_ae[θ_x,j, u_y,i] = 3L/20 P_θp (the entry misprinted as -13L/420 e in the thesis)
    assert k_e[2, 3] == pytest.approx(7 * L / 20 * k_se[1, 2])
    assert c_e[9, 1] == pytest.approx(3 * L / 20 * c_se[2, 0])
    # the u_x columns and rows are empty; the sum of the translational rows carries the total force
    assert not np.any(k_e[[0, 6]]) and not np.any(c_e[:, [0, 6]])
    ones = np.zeros(12)
    ones[[2, 8]] = 1.0  # a rigid unit heave of the element
    f = c_e @ ones
    assert f[2] + f[8] == pytest.approx(c_se[1, 1] * L)


def test_assembled_global_matrix_projects_like_the_pair_projections():
    m = sine_deck(n_pts=15, length=300.0)
    P = np.random.default_rng(3).normal(size=(3, 3))
    phi = modal_dof_shapes(m)
    glob = assemble(m.x, P)
    g = pair_projections(m, "consistent")
    np.testing.assert_allclose(
        phi.T @ glob @ phi, np.einsum("rs,rsmn->mn", P, g), rtol=1e-12, atol=1e-9
    )


def test_consistent_projection_is_exact_for_cubic_fields():
    # Hermite elements represent cubics exactly, so ∫ h θ dx of two cubic "modes" is exact.
    x = np.array([0.0, 2.0, 5.0, 9.0, 10.0])
    h = lambda t: 1 + t - 0.3 * t**2 + 0.02 * t**3  # noqa: E731
    dh = lambda t: 1 - 0.6 * t + 0.06 * t**2  # noqa: E731
    from torchbuffet.structure.modal import ModalModel

    shapes = np.zeros((5, 3, 2))
    rot = np.zeros((5, 2, 2))
    shapes[:, 1, 0] = h(x)
    rot[:, 0, 0] = -dh(x)
    shapes[:, 2, 1] = 0.5 * x  # linear torsion
    m = ModalModel(
        frequencies=[1.0, 2.0],
        damping_ratios=[0, 0],
        shapes=shapes,
        coordinates=np.column_stack([x, 0 * x, 0 * x]),
        rotations=rot,
    )
    g = pair_projections(m, "consistent")
    from scipy.integrate import quad

    exact_hh = quad(lambda t: h(t) ** 2, 0, 10)[0]
    exact_ht = quad(lambda t: h(t) * 0.5 * t, 0, 10)[0]
    assert g[1, 1, 0, 0] == pytest.approx(exact_hh, rel=1e-12)
    assert g[1, 2, 0, 1] == pytest.approx(exact_ht, rel=1e-12)


def test_lumped_and_consistent_converge_to_closed_form_at_their_orders():
    # Given sine modes on a non-uniform grid, when the grid is halved, then the lumped (tributary,
    # trapezoidal) projection error falls like h²; the consistent one like h⁴ for the bending
    # pairs (cubic Hermite p, h) and like h² for pairs with θ (linear torsion shape functions).
    length = 600.0
    exact = exact_projections(length)

    def grid(n):
        u = np.linspace(0, 1, n)
        return length * (u + 0.15 * np.sin(np.pi * u) ** 2 * np.sin(2 * np.pi * u))

    bend = (slice(0, 2), slice(0, 2))
    err = {"lumped": [], "consistent": [], "consistent bending": []}
    for n in (11, 21, 41):
        m = sine_deck(x=grid(n), length=length)
        lumped = pair_projections(m, "lumped") - exact
        cons = pair_projections(m, "consistent") - exact
        err["lumped"].append(np.max(np.abs(lumped)))
        err["consistent"].append(np.max(np.abs(cons)))
        err["consistent bending"].append(np.max(np.abs(cons[bend])))
    order = {d: np.log2(np.array(e[:-1]) / np.array(e[1:])) for d, e in err.items()}
    assert np.all(order["lumped"] > 1.8), order
    assert np.all(order["consistent"] > 1.8), order
    assert np.all(order["consistent bending"] > 3.6), order
    assert err["consistent bending"][-1] < err["lumped"][-1] / 100


def test_uniform_grid_lumping_is_exact_for_sine_modes():
    # The trapezoidal rule is exact for trigonometric polynomials of degree < n_intervals.
    m = sine_deck(n_pts=21)
    np.testing.assert_allclose(pair_projections(m, "lumped"), exact_projections(), atol=1e-9)
    assert len(DEFAULT_MODES) == m.n_modes


def test_consistent_needs_rotations():
    m = sine_deck(n_pts=5)
    from dataclasses import replace

    bare = replace(m, rotations=None)
    with pytest.raises(ConfigurationError, match="rotations"):
        pair_projections(bare, "consistent")
    with pytest.raises(ConfigurationError, match="discretisation"):
        pair_projections(m, "exact")
