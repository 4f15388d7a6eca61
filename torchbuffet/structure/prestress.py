"""Initial equilibrium of cable-supported structures: dead load plus cable pretension.

The initial (as-built) configuration of a cable-stayed bridge is the equilibrium of the dead
load with the stay tensions (thesis Section 6.2.2.5). The thesis adjusted the design tensions in
ANSYS until the computed deck alignment matched the measured one. Here the tensions are found by
the *linear zero-displacement method*: with the truss initial forces N0 as unknowns, the linear
static displacements are affine in N0,

    u(N0) = K⁻¹ Tᵀ (F_dead + B N0),

where column c of B holds the nodal loads of a unit initial force in truss c (it pulls its two
end nodes towards each other). The unknowns are chosen so that selected displacements (the
vertical deflections at the deck anchorages, and e.g. the longitudinal tower-top displacements)
vanish in the least-squares sense, subject to bounds (non-negative tensions):

    min_x ‖W S u(G x)‖² + ‖P x‖²   subject to   lower <= x <= upper,

solved by :func:`scipy.optimize.lsq_linear` (bounded-variable least squares). The exact
zero-displacement problem is ill-conditioned: neighbouring stays can trade large opposite
tension changes for tiny deflection changes, so the optional penalty matrix P [m/N] (e.g.
second differences of the stresses along each fan, scaled by an "exchange rate" between
deflection and tension roughness) selects a smooth tension distribution at a small cost in
residual deflection, which is reported. ``G`` maps the unknowns to the trusses (e.g. one
unknown per symmetric pair of cables). The result is a linear equilibrium state whose member
forces N (cables N0 + EA·δ/L, and the deck and tower axial forces) give the geometric stiffness
K_G(N) of the prestressed modal analysis ("case 1" of Table 6.3).

References
----------
.. [1] Thesis Section 6.2.2.5 (initial equilibrium configuration).
.. [2] D.-W. Chen, F. T. K. Au, L. G. Tham, P. K. K. Lee, "Determination of initial cable
   forces in prestressed concrete cable-stayed bridges for given design deck profiles using the
   force equilibrium method", *Computers & Structures* 74 (2000) 1–9 (zero-displacement and
   related methods).
.. [3] W.-X. Ren, X.-L. Peng, "Baseline finite element modeling of a large span cable-stayed
   bridge through field ambient vibration tests", *Computers & Structures* 83 (2005) 536–550.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from .._checks import finite_array
from ..errors import ConfigurationError, FitError, ShapeError, expected_given
from .fe import DOF_NAMES, MemberForces, StaticSolution, StructureModel, _factorise, static_solve

__all__ = ["Equilibrium", "zero_displacement_pretensions"]


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """A dead-load equilibrium state with cable pretensions.

    Attributes
    ----------
    pretensions : numpy.ndarray
        [N] initial axial force N0 of every truss, shape (n_trusses,).
    static : StaticSolution
        The linear static solution under the loads and N0 (displacements, reactions, forces).
    targets : numpy.ndarray
        (node, dof index) of the controlled displacements, shape (n_targets, 2).
    residual : numpy.ndarray
        [m or rad] controlled displacements at equilibrium, shape (n_targets,).
    dead_load_only : numpy.ndarray
        [m or rad] the same displacements under the loads with N0 = 0 (for scale).
    optimality : float
        Final optimality measure of :func:`scipy.optimize.lsq_linear`.
    active_bounds : int
        Number of unknowns at a bound.
    """

    pretensions: np.ndarray
    static: StaticSolution
    targets: np.ndarray
    residual: np.ndarray
    dead_load_only: np.ndarray
    optimality: float
    active_bounds: int

    @property
    def forces(self) -> MemberForces:
        """[N] member axial forces at equilibrium (tension > 0), for K_G."""
        return self.static.forces

    @property
    def max_residual(self) -> float:
        """[m] largest absolute controlled displacement at equilibrium."""
        return float(np.max(np.abs(self.residual))) if self.residual.size else 0.0

    @property
    def rms_residual(self) -> float:
        """[m] root-mean-square controlled displacement at equilibrium."""
        return float(np.sqrt(np.mean(self.residual**2))) if self.residual.size else 0.0

    def summary(self) -> str:
        """Residual deflections and the range of the tensions."""
        t = self.static.forces.truss
        return (
            f"Equilibrium: {self.targets.shape[0]} controlled displacements; residual max "
            f"{1e3 * self.max_residual:.3g} mm, rms {1e3 * self.rms_residual:.3g} mm (dead load "
            f"alone: max {1e3 * np.max(np.abs(self.dead_load_only)):.4g} mm); "
            f"cable forces {t.min() / 1e6:.3g}–{t.max() / 1e6:.3g} MN; "
            f"{self.active_bounds} unknown(s) at a bound"
        )


def _targets(model: StructureModel, targets) -> np.ndarray:
    rows = []
    for item in targets:
        node, dof = item
        node = model._check_node("target node", node)
        d = DOF_NAMES.index(dof) if isinstance(dof, str) else int(dof)
        if not 0 <= d < 6:
            raise ConfigurationError(expected_given("target DOF", f"one of {DOF_NAMES}", dof))
        rows.append((node, d))
    if not rows:
        raise ConfigurationError(expected_given("targets", "at least one (node, dof)", targets))
    return np.array(rows, dtype=int)


def zero_displacement_pretensions(
    model: StructureModel,
    targets: Sequence[tuple[int, str | int]],
    *,
    loads: np.ndarray | None = None,
    trusses: Sequence[int] | np.ndarray | None = None,
    groups: Sequence[int] | np.ndarray | None = None,
    bounds: tuple[float, float] = (0.0, np.inf),
    weights: Sequence[float] | np.ndarray | None = None,
    penalty: np.ndarray | None = None,
) -> Equilibrium:
    """Truss pretensions that null selected dead-load displacements (least squares, bounded).

    Parameters
    ----------
    model : StructureModel
        The structure; its current pretensions are kept for trusses that are not unknowns.
    targets : sequence of (node, dof)
        Displacements to null, e.g. ``[(anchor, "uz"), ...]``; dof by name or index.
    loads : array_like, optional
        [N, N m] loads, shape (n_nodes, 6); default the dead load ``model.gravity_loads()``.
    trusses : sequence of int, optional
        Trusses whose N0 are unknown; default all.
    groups : sequence of int, optional
        Unknown index of each of ``trusses`` (trusses sharing an index get the same N0, e.g.
        the two cable planes); default one unknown per truss.
    bounds : (float, float), optional
        [N] bounds on every unknown; default non-negative tensions.
    weights : sequence of float, optional
        Weight of each target in the least-squares sum (default 1).
    penalty : array_like, optional
        [m/N] regularisation matrix P, shape (n_penalty, n_unknowns): ‖P x‖² is added to the
        objective (default none).

    Returns
    -------
    Equilibrium
        The pretensions, the static state and the residual displacements.

    Raises
    ------
    FitError
        If the least-squares solver fails.
    """
    a = model.assemble()
    tg = _targets(model, targets)
    F = model.gravity_loads() if loads is None else finite_array("loads [N, N m]", loads)
    if F.size != model.n_dofs:
        raise ShapeError(expected_given("loads", f"shape ({model.n_nodes}, 6)", F))
    unknown = np.arange(model.n_trusses) if trusses is None else np.asarray(trusses, dtype=int)
    if unknown.size == 0 or np.any((unknown < 0) | (unknown >= model.n_trusses)):
        raise ConfigurationError(
            expected_given("trusses", f"indices in 0..{model.n_trusses - 1}", unknown)
        )
    grp = np.arange(unknown.size) if groups is None else np.asarray(groups, dtype=int)
    if grp.shape != unknown.shape or grp.min() < 0:
        raise ShapeError(expected_given("groups", f"{unknown.size} indices >= 0", grp))
    n_x = int(grp.max()) + 1
    G = np.zeros((model.n_trusses, n_x))
    G[unknown, grp] = 1.0
    w = np.ones(tg.shape[0]) if weights is None else finite_array("weights", weights, ndim=1)
    if w.shape != (tg.shape[0],):
        raise ShapeError(expected_given("weights", f"shape ({tg.shape[0]},)", w))

    N_known = model.pretensions.copy()
    N_known[unknown] = 0.0
    K_r = a.reduce(a.K_full)
    lu = _factorise(a, K_r, "zero_displacement_pretensions")
    rhs0 = a.T.T @ (F.ravel() + a.pretension_loads(N_known))
    B = (a.pretension_influence() @ G) if model.n_trusses else np.zeros((model.n_dofs, 0))
    rhs = np.column_stack([rhs0, a.T.T @ B])
    sol = lu.solve(rhs)
    rows = 6 * tg[:, 0] + tg[:, 1]
    U = (a.T[rows] @ sol) * w[:, None]
    u0, A = U[:, 0], U[:, 1:]
    b = -u0
    if penalty is not None:
        P = finite_array("penalty [m/N]", penalty, ndim=2)
        if P.shape[1] != n_x:
            raise ShapeError(expected_given("penalty [m/N]", f"shape (n, {n_x})", P))
        A = np.vstack([A, P])
        b = np.concatenate([b, np.zeros(P.shape[0])])
    # scale the columns so the solver works with O(1) unknowns
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    lo, hi = bounds
    res = lsq_linear(A / scale, b, bounds=(lo * scale, hi * scale), method="bvls")
    if not res.success and res.status <= 0:
        raise FitError(f"zero_displacement_pretensions: lsq_linear failed ({res.message})")
    x = res.x / scale
    N0 = N_known + G @ x
    static = static_solve(model, F, pretensions=N0)
    resid = static.displacements[tg[:, 0], tg[:, 1]]
    return Equilibrium(
        pretensions=N0,
        static=static,
        targets=tg,
        residual=resid,
        dead_load_only=u0 / w,
        optimality=float(res.optimality),
        active_bounds=int(np.count_nonzero(res.active_mask)),
    )
