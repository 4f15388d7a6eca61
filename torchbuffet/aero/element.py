"""Consistent aeroelastic matrices of a 3-D beam element (thesis Eqs. 5.6-5.11, Appendix 1).

DOF order (per node, nodes i then j; 12 per element)
----------------------------------------------------
``(u_x, u_y, u_z, θ_x, θ_y, θ_z)`` for a beam along +x, so the deck DOFs are p = u_y, h = u_z,
θ = θ_x, and the bending rotations are θ_z = dv/dx and θ_y = -dw/dx (right-handed rotations about
+z and +y), as in the ModalModel's ``rotations``.

Shape functions (own derivation; the printed Eq. 5.8b is garbled and the printed N2/N6 signs
cannot hold for both planes - ERRATA 14)
------------------------------------------------------------------------------------------
With ξ = x/L and the cubic Hermite functions::

    H1 = 1 - 3ξ² + 2ξ³,   H2 = L(ξ - 2ξ² + ξ³),   H3 = 3ξ² - 2ξ³,   H4 = L(-ξ² + ξ³),

the fields inside the element are::

    p(x) = H1 u_y,i + H2 θ_z,i + H3 u_y,j + H4 θ_z,j
    h(x) = H1 u_z,i - H2 θ_y,i + H3 u_z,j - H4 θ_y,j          (θ_y = -dw/dx)
    θ(x) = (1 - ξ) θ_x,i + ξ θ_x,j

i.e. ``(p, h, θ)ᵀ = N X^e`` with N of shape (3, 12) (:func:`shape_functions`).

Element matrices
----------------
For a section force per unit length ``F = P q`` (P constant along the element, shape (3, 3),
rows (F_y, F_z, M_x), columns (p, h, θ)), the consistent nodal forces are
``F^e = ∫_0^L Nᵀ P N dx X^e`` (Eq. 5.9). :func:`element_matrix` evaluates the integral in closed
form from the one-dimensional integrals of products of H1..H4 and the linear functions (the
familiar 13L/35, 11L²/210, 9L/70, 13L²/420, L³/105, L³/140 and 7L/20, 3L/20, L²/20, L²/30, L/3,
L/6 coefficients). With P = K_se or C_se of the quasi-steady model
(:func:`~torchbuffet.aero.section.quasi_steady_matrices`) these are the element aeroelastic
stiffness and damping matrices K_ae^e and C_ae^e of Eq. (5.11)
(:func:`element_aeroelastic_matrices`),
derived here instead of transcribed from the misprinted Appendix 1 (ERRATA 14); the tests check
them against Gauss quadrature of Nᵀ P N.

Assembled over the deck elements between consecutive load points (the Matrix27 elements of the
thesis) and projected on the modes, they give full (coupled) modal matrices;
:func:`pair_projections` does this once for the nine (force, motion) pairs so that any section
matrix can be projected by a contraction.
"""

from __future__ import annotations

import numpy as np

from .._checks import check_shape, finite_array, positive
from ..errors import ConfigurationError, expected_given
from .section import SectionAero, quasi_steady_matrices

__all__ = [
    "DOFS_PER_NODE",
    "assemble",
    "element_aeroelastic_matrices",
    "element_matrix",
    "modal_dof_shapes",
    "pair_projections",
    "shape_functions",
]

DOFS_PER_NODE = 6

# (dof index in the 12-vector, basis function index, sign) for p, h and θ. Basis 0..3 are
# H1..H4 (Hermite), 4..5 are (1 - ξ, ξ) (linear).
_FIELDS = (
    ((1, 0, 1.0), (5, 1, 1.0), (7, 2, 1.0), (11, 3, 1.0)),  # p = u_y with θ_z = dv/dx
    ((2, 0, 1.0), (4, 1, -1.0), (8, 2, 1.0), (10, 3, -1.0)),  # h = u_z with θ_y = -dw/dx
    ((3, 4, 1.0), (9, 5, 1.0)),  # θ = θ_x
)


def _basis_integrals(L: float) -> np.ndarray:
    """∫_0^L b_a b_b dx for the six basis functions (H1..H4, 1-ξ, ξ), shape (6, 6), closed form."""
    g = np.empty((6, 6))
    hh = np.array(
        [
            [13 * L / 35, 11 * L**2 / 210, 9 * L / 70, -13 * L**2 / 420],
            [11 * L**2 / 210, L**3 / 105, 13 * L**2 / 420, -(L**3) / 140],
            [9 * L / 70, 13 * L**2 / 420, 13 * L / 35, -11 * L**2 / 210],
            [-13 * L**2 / 420, -(L**3) / 140, -11 * L**2 / 210, L**3 / 105],
        ]
    )
    hl = np.array(
        [
            [7 * L / 20, 3 * L / 20],
            [L**2 / 20, L**2 / 30],
            [3 * L / 20, 7 * L / 20],
            [-(L**2) / 30, -(L**2) / 20],
        ]
    )
    ll = np.array([[L / 3, L / 6], [L / 6, L / 3]])
    g[:4, :4] = hh
    g[:4, 4:] = hl
    g[4:, :4] = hl.T
    g[4:, 4:] = ll
    return g


def shape_functions(xi, L: float) -> np.ndarray:
    """Shape-function matrix N at ξ = x/L, shape (n_xi, 3, 12) (module docstring).

    Parameters
    ----------
    xi : array_like
        [-] local coordinates in [0, 1], shape (n_xi,).
    L : float
        [m] element length.
    """
    L = positive("L [m] element length", L)
    x = np.atleast_1d(np.asarray(xi, dtype=float))
    basis = np.stack(
        [
            1 - 3 * x**2 + 2 * x**3,
            L * (x - 2 * x**2 + x**3),
            3 * x**2 - 2 * x**3,
            L * (-(x**2) + x**3),
            1 - x,
            x,
        ],
        axis=-1,
    )
    n = np.zeros((x.size, 3, 12))
    for r, terms in enumerate(_FIELDS):
        for dof, b, sign in terms:
            n[:, r, dof] = sign * basis[:, b]
    return n


def _pair_blocks(L: float) -> np.ndarray:
    """M[r, s] = ∫_0^L N_rᵀ N_s dx, shape (3, 3, 12, 12), closed form."""
    g = _basis_integrals(L)
    m = np.zeros((3, 3, 12, 12))
    for r, tr in enumerate(_FIELDS):
        for s, ts in enumerate(_FIELDS):
            for dr, br, sr in tr:
                for ds, bs, ss in ts:
                    m[r, s, dr, ds] += sr * ss * g[br, bs]
    return m


def element_matrix(P, L: float) -> np.ndarray:
    """Consistent element matrix ∫_0^L Nᵀ P N dx, shape (12, 12), for a constant section matrix.

    Parameters
    ----------
    P : array_like
        Section coefficient matrix per unit length, shape (3, 3): rows (F_y, F_z, M_x), columns
        (p, h, θ).
    L : float
        [m] element length.
    """
    p = finite_array("P section matrix", P, ndim=2)
    check_shape("P section matrix", p, (3, 3))
    L = positive("L [m] element length", L)
    return np.einsum("rs,rsab->ab", p, _pair_blocks(L))


def element_aeroelastic_matrices(
    section: SectionAero, U: float, L: float
) -> tuple[np.ndarray, np.ndarray]:
    """Element aeroelastic stiffness and damping matrices K_ae^e, C_ae^e (Eq. 5.11), (12, 12) each.

    The element force is ``F^e = K_ae^e X^e + C_ae^e Ẋ^e`` (force on the structure), from the
    quasi-steady section forces of Eq. (5.5)
    (:func:`~torchbuffet.aero.section.quasi_steady_matrices`).

    Parameters
    ----------
    section : SectionAero
    U : float
        [m/s] mean wind speed.
    L : float
        [m] element length.
    """
    k, c = quasi_steady_matrices(section, U)
    return element_matrix(k, L), element_matrix(c, L)


def assemble(x, P) -> np.ndarray:
    """Global consistent matrix of the deck elements between consecutive load points.

    This is the assembly of the thesis's Matrix27 elements restricted to the deck nodes.

    Parameters
    ----------
    x : array_like
        [m] strictly increasing along-deck coordinates of the nodes, shape (n_pts,), n_pts >= 2.
    P : array_like
        Section matrix, shape (3, 3).

    Returns
    -------
    numpy.ndarray
        Shape (6 n_pts, 6 n_pts), DOFs node-major in the order of the module docstring.
    """
    x = finite_array("x [m] node coordinates", x, ndim=1)
    if x.size < 2 or np.any(np.diff(x) <= 0):
        raise ConfigurationError(
            expected_given("x [m] node coordinates", "at least 2 strictly increasing values", x)
        )
    n = x.size
    out = np.zeros((DOFS_PER_NODE * n, DOFS_PER_NODE * n))
    for e, L in enumerate(np.diff(x)):
        s = slice(DOFS_PER_NODE * e, DOFS_PER_NODE * (e + 2))
        out[s, s] += element_matrix(P, L)
    return out


def modal_dof_shapes(modal) -> np.ndarray:
    """Mode shapes at the 6 DOFs of every load point, shape (6 n_pts, n_modes).

    u_x from ``modal.longitudinal`` (zeros if absent; it does not enter the aeroelastic
    matrices), (u_y, u_z, θ_x) from ``modal.shapes`` and (θ_y, θ_z) from ``modal.rotations``.

    Raises
    ------
    ConfigurationError
        If the ModalModel has no rotations (the consistent matrices need them; use the lumped
        discretisation instead).
    """
    if modal.rotations is None:
        raise ConfigurationError(
            expected_given(
                "ModalModel.rotations (theta_y, theta_z) for the consistent discretisation",
                "an array of shape (n_pts, 2, n_modes) (or use discretisation='lumped')",
                None,
            )
        )
    n_pts, n_modes = modal.n_pts, modal.n_modes
    phi = np.zeros((n_pts, DOFS_PER_NODE, n_modes))
    if modal.longitudinal is not None:
        phi[:, 0] = modal.longitudinal
    phi[:, 1:4] = modal.shapes
    phi[:, 4:6] = modal.rotations
    return phi.reshape(n_pts * DOFS_PER_NODE, n_modes)


def pair_projections(modal, discretisation: str = "consistent") -> np.ndarray:
    """Modal projections G[r, s] of the nine (force, motion) pairs, shape (3, 3, n_modes, n_modes).

    For a section matrix P constant along the deck, the modal matrix is
    ``Σ_rs P[r, s] G[r, s]``:

    * ``"lumped"``: G[r, s] = Σ_i ℓ_i φ_r(x_i) φ_s(x_i)ᵀ with the tributary lengths ℓ_i of the
      ModalModel (strip theory at the load points, as the APDL script applies the loads);
    * ``"consistent"``: G[r, s] = Φᵀ (Σ_e ∫ N_rᵀ N_s dx) Φ over the elements between consecutive
      load points (the assembled Matrix27 elements), needing the ModalModel's rotations.

    Parameters
    ----------
    modal : ModalModel
    discretisation : {"consistent", "lumped"}
    """
    if discretisation == "lumped":
        phi = np.transpose(modal.shapes, (1, 0, 2))  # (3, n_pts, n_modes)
        return np.einsum("rim,i,sin->rsmn", phi, modal.tributary_lengths, phi)
    if discretisation != "consistent":
        raise ConfigurationError(
            expected_given("discretisation", "'consistent' or 'lumped'", discretisation)
        )
    phi = modal_dof_shapes(modal).reshape(modal.n_pts, DOFS_PER_NODE, modal.n_modes)
    x = modal.x
    if x.size < 2:
        raise ConfigurationError(
            expected_given("ModalModel load points", "at least 2 for elements", x.size)
        )
    out = np.zeros((3, 3, modal.n_modes, modal.n_modes))
    for e, L in enumerate(np.diff(x)):
        pe = phi[e : e + 2].reshape(2 * DOFS_PER_NODE, modal.n_modes)
        out += np.einsum("am,rsab,bn->rsmn", pe, _pair_blocks(L), pe)
    return out
