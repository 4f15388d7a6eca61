"""Flutter and divergence of a bridge by complex eigenvalues of the aeroelastic system.

The structure enters as modal matrices (M, C, K) — from a
:class:`~torchbuffet.structure.modal.ModalModel` or given directly — and the motion-induced forces
as a modal operator Q_se(ω) (n_modes, n_modes), the force *on* the structure per unit modal
displacement of a harmonic motion q = q̂ e^{iωt} (thesis Eqs. 5.12–5.14, 5.17)::

    [-ω² M + iω C + K - Q_se(ω)] q̂ = 0.

Conventions
-----------
* ``omega`` is circular frequency [rad/s]; reported frequencies ``f`` are in [Hz].
* A self-excited model at one speed is ``None`` / ``"none"`` (no aeroelastic forces), an object
  with ``.transfer(omega) -> (n_f, n_modes, n_modes)`` (such as
  :class:`~torchbuffet.aero.self_excited.LinearSelfExcited`), or a callable with the same
  signature as ``.transfer``.
* For speed sweeps the self-excited model is a *factory* ``U -> model at U`` [m/s], because
  tabulated flutter derivatives depend on U through the reduced frequency K = ωB/U.
* Eigenvalues λ = σ + iω_d [1/s] of the motion e^{λt}; the damping ratio is ζ = -σ/|λ| and the
  frequency f = ω_d / 2π. ζ < 0 means the motion grows (flutter, or divergence if ω_d = 0).

Methods
-------
p-k (:func:`pk_flutter`, :func:`aeroelastic_modes` with ``method="pk"``)
    For each speed and each mode, the operator is evaluated at a trial frequency ω and split into
    stiffness and damping, K_ae = Re Q_se(ω) and C_ae = Im Q_se(ω)/ω — the form in which Scanlan's
    derivatives are defined — and the real quadratic eigenproblem
    λ² M + λ (C - C_ae) + (K - K_ae) = 0 is solved; ω is updated to Im λ of the tracked root
    until it stops changing (Hassig 1971; the "modified" p-k of Rodden & Johnson 1994). At a
    neutral root (σ = 0) this is exactly det[-ω²M + iωC + K - Q_se(ω)] = 0, so the critical speed
    is exact; away from it the damping is the usual p-k approximation. For an operator whose K_ae
    and C_ae do not depend on ω (quasi-steady) p-k reproduces the state-space eigenvalues exactly.
State space (:func:`state_space_flutter`)
    For a rational-function (RFA) model the eigenvalues of the first-order state matrix of
    :meth:`LinearSelfExcited.state_matrix` built at each speed are exact; the critical speed is
    where the largest real part crosses zero.
Divergence (:func:`divergence_speed`)
    The static stiffness K - K_ae(U) loses definiteness: with K_ae = U² K_1 (quasi-steady) this is
    the generalised eigenproblem K x = U² K_1 x; otherwise the first sign change of
    det[K⁻¹(K - Re Q_se(ω=0; U))] is bracketed on a speed grid and refined by Brent's method.

Self-excited models by name (:data:`SELF_EXCITED_MODELS`, :func:`self_excited_operator`,
:func:`self_excited_factory`): ``none``, ``quasi_steady`` and ``rational`` are the aerodynamics
package's :class:`~torchbuffet.aero.self_excited.LinearSelfExcited` builders; ``tabulated``
evaluates flutter derivatives (e.g. Appendix 2) at every frequency through
:func:`~torchbuffet.aero.self_excited.frequency_domain_operator` (p-k only: it has no state
matrix).

Critical speeds are bracketed on the user's speed grid (first sign change of a branch's damping,
or of the largest real part) and refined by :func:`scipy.optimize.brentq`.

References
----------
.. [1] Theodorsen, T. (1935). General theory of aerodynamic instability and the mechanism of
   flutter. NACA Report 496.
.. [2] Hassig, H. J. (1971). An approximate true damping solution of the flutter equation by
   determinant iteration. J. Aircraft 8(11), 885–889.
.. [3] Rodden, W. P., Johnson, E. H. (1994). MSC/NASTRAN Aeroelastic Analysis User's Guide,
   §2.6 (the p-k method).
.. [4] Scanlan, R. H., Tomko, J. J. (1971). Airfoil and bridge deck flutter derivatives.
   J. Eng. Mech. Div. ASCE 97, 1717–1737.
.. [5] Agar, T. J. A. (1989). Aerodynamic flutter analysis of suspension bridges by a modal
   technique. Eng. Struct. 11, 75–82.
.. [6] Selberg, A. (1961). Oscillation and aerodynamic stability of suspension bridges. Acta
   Polytechnica Scandinavica, Ci 13; in the form of Strømmen, E. (2010). Theory of Bridge
   Aerodynamics, 2nd ed., Springer, Ch. 7.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from scipy.optimize import brentq, linear_sum_assignment

from .._checks import check_shape, finite_array, positive, positive_int, reject_unknown
from .._registry import Registry
from ..aero.flutter_derivatives import ExtrapolationWarning
from ..aero.rational import fit_rational
from ..aero.self_excited import build_self_excited, frequency_domain_operator
from ..errors import (
    ConfigurationError,
    ConvergenceError,
    ShapeError,
    expected_given,
)
from ..structure.modal import ModalModel

__all__ = [
    "SELF_EXCITED_MODELS",
    "AeroelasticModes",
    "DivergenceResult",
    "FlutterResult",
    "aeroelastic_modes",
    "divergence_speed",
    "modal_aerodynamic_damping",
    "pk_flutter",
    "selberg_flutter_speed",
    "self_excited_factory",
    "self_excited_operator",
    "state_space_flutter",
]

Transfer = Callable[[np.ndarray], np.ndarray]


# ---------------------------------------------------------------------------------------------
# inputs
# ---------------------------------------------------------------------------------------------
def _structural_matrices(structure: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of a ModalModel or of a ``(mass, damping, stiffness)`` triple."""
    if isinstance(structure, ModalModel):
        return structure.mass_matrix, structure.damping_matrix, structure.stiffness_matrix
    if isinstance(structure, (tuple, list)) and len(structure) == 3:
        mats = [
            finite_array(f"structure {nm} matrix", a, ndim=2)
            for nm, a in zip(("mass", "damping", "stiffness"), structure)
        ]
        n = mats[0].shape[0]
        for nm, a in zip(("mass", "damping", "stiffness"), mats):
            check_shape(f"structure {nm} matrix", a, (n, n))
        return mats[0], mats[1], mats[2]
    raise ConfigurationError(
        expected_given(
            "structure", "a ModalModel or a (mass, damping, stiffness) triple", structure
        )
    )


def _as_transfer(self_excited: Any, n: int, what: str = "self_excited") -> Transfer | None:
    """Return ``omega -> Q_se(omega)`` (n_f, n, n) complex, or None for no self-excited forces."""
    if _is_none(self_excited):
        return None
    if isinstance(self_excited, str):
        raise ConfigurationError(
            expected_given(
                what, "None, 'none', an object with .transfer(omega) or a callable", self_excited
            )
        )
    fn = getattr(self_excited, "transfer", None)
    if fn is None:
        if not callable(self_excited):
            raise ConfigurationError(
                expected_given(
                    what, "an object with .transfer(omega) or a callable omega -> Q", self_excited
                )
            )
        fn = self_excited

    def transfer(omega: np.ndarray) -> np.ndarray:
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        q = np.asarray(fn(w), dtype=complex)
        if q.shape != (w.size, n, n):
            raise ShapeError(
                f"{what}.transfer(omega): expected shape ({w.size}, {n}, {n}), got {q.shape}"
            )
        return q

    return transfer


@contextmanager
def _summarised_extrapolation(what: str):
    """Collect the ExtrapolationWarnings of tabulated flutter derivatives into one warning.

    A table read outside its U/(fB) range warns at every evaluation, and a quadrature or a p-k
    sweep evaluates the operator thousands of times; the warnings are recorded here and reported
    once, with their count and the first message. Other warnings are re-issued unchanged.
    """
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", ExtrapolationWarning)
        try:
            yield
        finally:
            caught = list(rec)
    ext = [w for w in caught if issubclass(w.category, ExtrapolationWarning)]
    for w in caught:
        if not issubclass(w.category, ExtrapolationWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if ext:
        warnings.warn(
            f"{what}: the self-excited operator read its flutter-derivative tables outside their "
            f"range in {len(ext)} evaluations and extrapolated them; first: {ext[0].message}",
            ExtrapolationWarning,
            stacklevel=3,
        )


def _speeds(speeds: Any, *, min_len: int = 1) -> np.ndarray:
    u = finite_array("speeds [m/s]", speeds, ndim=1)
    if u.size < min_len or np.any(u < 0) or np.any(np.diff(u) <= 0):
        raise ConfigurationError(
            expected_given("speeds [m/s]", f"at least {min_len} strictly increasing values >= 0", u)
        )
    return u


def _unit(x: np.ndarray) -> np.ndarray:
    """Normalise a complex vector to unit length with its largest component real positive."""
    k = int(np.argmax(np.abs(x)))
    nrm = np.linalg.norm(x)
    if nrm == 0:
        return x
    return x * (np.abs(x[k]) / x[k]) / nrm


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of ``a`` (n, p) and a vector ``b`` (n,)."""
    num = np.abs(b.conj() @ a) ** 2
    den = np.sum(np.abs(a) ** 2, axis=0) * np.sum(np.abs(b) ** 2)
    return num / np.where(den > 0, den, 1.0)


def _damping_ratio(lam: np.ndarray) -> np.ndarray:
    lam = np.asarray(lam)
    return -lam.real / np.where(np.abs(lam) > 0, np.abs(lam), 1.0)


def _first_order(m_inv: np.ndarray, c: np.ndarray, k: np.ndarray) -> np.ndarray:
    n = k.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -m_inv @ k
    a[n:, n:] = -m_inv @ c
    return a


def _is_none(self_excited: Any) -> bool:
    return self_excited is None or (
        isinstance(self_excited, str) and self_excited.lower() == "none"
    )


def _undamped_modes(m: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ω_j² and mass-normalised shapes of the undamped structure.

    Diagonal (modal) matrices keep their order, so branch j is modal coordinate j of a
    ModalModel whatever the order of its frequencies; general matrices use
    :func:`scipy.linalg.eigh` (ascending frequency).
    """
    if not (np.any(m - np.diag(np.diag(m))) or np.any(k - np.diag(np.diag(k)))):
        return np.diag(k) / np.diag(m), np.diag(1 / np.sqrt(np.diag(m)))
    return scipy.linalg.eigh(k, m)


def _structural_modes(m, c, k) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (Im > 0 branch per mode) and displacement shapes of the structure alone.

    The reference branches are the undamped modes (generalised symmetric eigenproblem); the
    damped eigenvalues are then matched to them, so light non-proportional damping is allowed.
    """
    w2, phi = _undamped_modes(m, k)
    if np.any(w2 <= 0):
        raise ConfigurationError(
            expected_given("structure stiffness", "a positive definite matrix", w2)
        )
    lam_all, vec_all = np.linalg.eig(_first_order(np.linalg.inv(m), c, k))
    n = k.shape[0]
    ref = [_unit(phi[:, j].astype(complex)) for j in range(n)]
    lam, vec = _assign(lam_all, vec_all[:n], 1j * np.sqrt(w2), ref)
    return lam, vec


def _assign(lam_all, vec_all, lam_ref, vec_ref):
    """Match eigenvalues (upper half plane) to reference branches by shape and proximity.

    The cost is 1 - MAC + ½ min(1, |λ - λ_ref| / |λ_ref|); the Hungarian algorithm
    (:func:`scipy.optimize.linear_sum_assignment`) gives each branch a distinct root, so two
    branches never collapse onto one eigenvalue.
    """
    n_br = len(vec_ref)
    scale = np.max(np.abs(lam_all)) if lam_all.size else 1.0
    cand = np.flatnonzero(lam_all.imag > -1e-12 * scale)
    if cand.size < n_br:
        cand = np.argsort(-lam_all.imag)[: max(n_br, cand.size)]
    cost = np.empty((n_br, cand.size))
    for j in range(n_br):
        mac = _mac(vec_all[:, cand], vec_ref[j])
        dist = np.minimum(1.0, np.abs(lam_all[cand] - lam_ref[j]) / max(abs(lam_ref[j]), 1e-300))
        cost[j] = 1.0 - mac + 0.5 * dist
    rows, cols = linear_sum_assignment(cost)
    order = np.empty(n_br, dtype=int)
    order[rows] = cand[cols]
    lam = lam_all[order]
    vec = np.stack([_unit(vec_all[:, i]) for i in order], axis=1)
    return lam, vec


# ---------------------------------------------------------------------------------------------
# p-k iteration at one speed
# ---------------------------------------------------------------------------------------------
class _PK:
    """p-k eigen-solver for one structure and one operator Q_se(ω) at a fixed speed."""

    def __init__(self, m, c, k, transfer: Transfer | None, *, omega_floor: float):
        self.m_inv = np.linalg.inv(m)
        self.c, self.k = c, k
        self.transfer = transfer
        self.omega_floor = omega_floor
        self.n = k.shape[0]

    def eig(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """All roots λ (2n,) and displacement eigenvectors (n, 2n) with Q_se frozen at ``omega``."""
        if self.transfer is None:
            c_eff, k_eff = self.c, self.k
        else:
            w = max(omega, self.omega_floor)
            q = self.transfer(np.array([w]))[0]
            # Scanlan's split: the in-phase part is stiffness, the quadrature part damping.
            k_eff = self.k - q.real
            c_eff = self.c - q.imag / w
        lam, vec = np.linalg.eig(_first_order(self.m_inv, c_eff, k_eff))
        return lam, vec[: self.n]

    @staticmethod
    def score(lam, vec, lam_ref, vec_ref) -> np.ndarray:
        """Match quality of roots to a reference: MAC - ½ min(1, |λ - λ_ref| / |λ_ref|)."""
        mac = _mac(vec, vec_ref)
        dist = np.minimum(1.0, np.abs(lam - lam_ref) / max(abs(lam_ref), 1e-300))
        return mac - 0.5 * dist

    def select(self, lam, vec, lam_ref, vec_ref, exclude=()) -> int:
        """Index of the root (upper half plane) that best continues the reference branch.

        ``exclude`` holds (λ, shape) of roots claimed by other branches; candidates with the
        same shape (MAC > 0.98) within 2 % of such a λ are skipped.
        """
        scale = np.max(np.abs(lam))
        cand = np.flatnonzero(lam.imag > -1e-12 * scale)
        keep = np.ones(cand.size, dtype=bool)
        for lam_x, vec_x in exclude:
            same = (_mac(vec[:, cand], vec_x) > 0.98) & (
                np.abs(lam[cand] - lam_x) < 0.02 * abs(lam_x)
            )
            keep &= ~same
        if np.any(keep):
            cand = cand[keep]
        return int(cand[np.argmax(self.score(lam[cand], vec[:, cand], lam_ref, vec_ref))])

    def track(
        self, lam_ref: complex, vec_ref: np.ndarray, *, tol: float, max_iter: int, exclude=()
    ):
        """Converge one branch: ω = Im λ(ω). Returns (λ, shape, iterations).

        ``iterations`` is -1 when the branch has no root ω = Im λ(ω) > 0 left (it has become
        overdamped); the root at the frequency floor is returned then, with Im λ ≈ 0.
        ``exclude`` is passed to :meth:`select`.
        """

        def step(omega: float):
            lam, vec = self.eig(omega)
            j = self.select(lam, vec, lam_ref, vec_ref, exclude)
            return lam[j], vec[:, j]

        floor = self.omega_floor
        omega = max(lam_ref.imag, floor)
        visited = [omega]
        for it in range(1, max_iter + 1):
            lam, x = step(omega)
            new = max(lam.imag, floor)
            if abs(new - omega) <= tol * max(omega, floor):
                return lam, _unit(x), it
            omega = new
            visited.append(omega)

        # Substitution converges only where |d Im λ / dω| < 1. Heavily damped branches with
        # strongly frequency-dependent derivatives (flat-plate heave at high speed) violate
        # that, so bracket a zero of g(ω) = Im λ(ω) - ω on a log grid and refine it by Brent's
        # method, choosing the bracket nearest to the last iterate.
        def g(w: float) -> float:
            return max(step(w)[0].imag, floor) - w

        top = 3 * max(max(visited), abs(lam_ref))
        grid = np.geomspace(floor, top, 80)
        vals = np.array([g(w) for w in grid])
        change = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
        if change.size:
            i = change[np.argmin(np.abs(np.log(grid[change] / omega)))]
            w_root = brentq(g, grid[i], grid[i + 1], xtol=tol * grid[i], rtol=tol)
            lam, x = step(w_root)
            return lam, _unit(x), max_iter + 80
        if np.all(vals <= 0):
            lam, x = step(floor)
            return lam, _unit(x), -1
        raise ConvergenceError(
            f"p-k iteration: expected a root of Im λ(ω) = ω for the branch starting at "
            f"λ = {lam_ref:.6g} 1/s, got none on (0, {top:.4g}] rad/s after {max_iter} "
            "substitution steps"
        )


def _pk_all(pk: _PK, ref_lam, ref_vec, *, tol: float, max_iter: int):
    """Converge every branch at one speed, then make the roots distinct.

    Branches are tracked independently, so two of them can converge onto one root where
    closely spaced modes veer. Such a pair is detected (same λ to 1e-6, MAC > 0.99); the branch
    that matches the shared root worse keeps tracking with that root excluded, until all roots
    are distinct (the p-k counterpart of the Hungarian matching of the state-space driver).
    """
    n_br = len(ref_vec)
    lam = np.empty(n_br, dtype=complex)
    vec = np.empty((pk.n, n_br), dtype=complex)
    its = np.empty(n_br, dtype=int)
    for j in range(n_br):
        lam[j], vec[:, j], its[j] = pk.track(ref_lam[j], ref_vec[j], tol=tol, max_iter=max_iter)
    exclude: list[list] = [[] for _ in range(n_br)]
    for _ in range(n_br):
        dup = None
        for a in range(n_br):
            for b in range(a + 1, n_br):
                if abs(lam[a] - lam[b]) <= 1e-6 * abs(lam[a]) and (
                    _mac(vec[:, [a]], vec[:, b])[0] > 0.99
                ):
                    dup = (a, b)
                    break
            if dup:
                break
        if dup is None:
            break
        a, b = dup
        sa = pk.score(lam[a], vec[:, [a]], ref_lam[a], ref_vec[a])[0]
        sb = pk.score(lam[b], vec[:, [b]], ref_lam[b], ref_vec[b])[0]
        loser, winner = (a, b) if sa < sb else (b, a)
        exclude[loser].append((lam[winner], vec[:, winner]))
        lam[loser], vec[:, loser], its[loser] = pk.track(
            ref_lam[loser], ref_vec[loser], tol=tol, max_iter=max_iter, exclude=exclude[loser]
        )
    return lam, vec, its


@dataclass(frozen=True, eq=False)
class AeroelasticModes:
    """Complex modes of the aeroelastic system at one mean wind speed.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        [1/s] λ_j = σ_j + iω_j, one per structural mode (the root of the upper half plane),
        shape (n_modes,), in the order of the structural modes they continue.
    shapes : numpy.ndarray
        Complex modal-coordinate shapes, shape (n_modes, n_modes), column j for branch j, unit
        norm, largest component real positive.
    method : str
        ``"state-space"`` (exact eigenvalues) or ``"pk"``.
    max_real_part : float
        [1/s] largest real part of *all* eigenvalues of the system (lag states included for the
        state-space method); > 0 means unstable.
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    method: str
    max_real_part: float

    @property
    def frequencies(self) -> np.ndarray:
        """[Hz] damped frequencies Im λ / 2π, shape (n_modes,)."""
        return self.eigenvalues.imag / (2 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """[-] total (structural + aerodynamic) damping ratios -Re λ / |λ|, shape (n_modes,)."""
        return _damping_ratio(self.eigenvalues)

    @property
    def stable(self) -> bool:
        """True when every eigenvalue has a negative real part."""
        return bool(self.max_real_part < 0)

    def summary(self) -> str:
        """A table of the aeroelastic modes."""
        lines = [
            f"AeroelasticModes ({self.method}): {'stable' if self.stable else 'UNSTABLE'}, "
            f"max Re λ = {self.max_real_part:.4g} 1/s",
            f"{'mode':>4} {'f [Hz]':>10} {'zeta [%]':>10}",
        ]
        for j, (f, z) in enumerate(zip(self.frequencies, self.damping_ratios)):
            lines.append(f"{j + 1:>4} {f:10.5f} {100 * z:10.4f}")
        return "\n".join(lines)


def aeroelastic_modes(
    structure: Any,
    self_excited: Any = None,
    *,
    method: str = "auto",
    tol: float = 1e-10,
    max_iter: int = 100,
) -> AeroelasticModes:
    """Frequencies and damping ratios of the coupled wind-bridge system at one speed.

    Parameters
    ----------
    structure : ModalModel or tuple of numpy.ndarray
        The structure, or its modal (mass, damping, stiffness) matrices, each (n_modes, n_modes).
    self_excited : None, "none", object with ``.transfer(omega)``, or callable
        Self-excited operator at the speed of interest (see the module docstring).
    method : {"auto", "pk", "state-space"}
        ``"state-space"`` needs ``self_excited.state_matrix`` (a
        :class:`~torchbuffet.aero.self_excited.LinearSelfExcited`) or no self-excited forces;
        ``"auto"`` uses it when available and p-k otherwise.
    tol : float
        [-] relative tolerance of the p-k frequency iteration.
    max_iter : int
        Iteration limit of the p-k substitution (the secant fallback has as many again).

    Returns
    -------
    AeroelasticModes
    """
    m, c, k = _structural_matrices(structure)
    n = k.shape[0]
    if method not in ("auto", "pk", "state-space"):
        raise ConfigurationError(expected_given("method", "'auto', 'pk' or 'state-space'", method))
    lam0, vec0 = _structural_modes(m, c, k)
    has_ss = self_excited is None or self_excited == "none" or hasattr(self_excited, "state_matrix")
    if method == "state-space" and not has_ss:
        raise ConfigurationError(
            expected_given(
                "self_excited for method='state-space'",
                "an object with .state_matrix (LinearSelfExcited) or None",
                self_excited,
            )
        )
    if method == "state-space" or (method == "auto" and has_ss):
        if _is_none(self_excited):
            a = _first_order(np.linalg.inv(m), c, k)
        else:
            a = np.asarray(self_excited.state_matrix(m, c, k))
        lam_all, vec_all = np.linalg.eig(a)
        lam, vec = _assign(lam_all, vec_all[:n], lam0, list(vec0.T))
        return AeroelasticModes(lam, vec, "state-space", float(np.max(lam_all.real)))
    transfer = _as_transfer(self_excited, n)
    pk = _PK(m, c, k, transfer, omega_floor=1e-6 * float(np.min(np.abs(lam0))))
    lam, vec, _ = _pk_all(pk, lam0, list(vec0.T), tol=tol, max_iter=max_iter)
    return AeroelasticModes(lam, vec, "pk", float(np.max(lam.real)))


def modal_aerodynamic_damping(structure: Any, self_excited: Any) -> np.ndarray:
    """Uncoupled modal aerodynamic damping ratios ζ_ae,n = -Im Q̃_nn(ω_n) / (2 ω_n²).

    Q̃ = Φᵀ Q_se Φ is the operator in mass-normalised undamped structural modes Φ (for a
    :class:`ModalModel`, Q̃_nn = Q_nn / m_n, in the model's mode order; for general matrices
    the modes come from :func:`scipy.linalg.eigh`, ascending), evaluated at the structural
    frequency ω_n. For a
    quasi-steady operator Q_se = K_ae + iω C_ae this is -C_ae,nn / (2 ω_n m_n) — the classical
    mode-by-mode aerodynamic damping, which ignores aerodynamic coupling and the frequency shift.

    Parameters
    ----------
    structure : ModalModel or tuple of numpy.ndarray
        The structure, or its modal (mass, damping, stiffness) matrices.
    self_excited : object with ``.transfer(omega)`` or callable
        Self-excited operator at one speed.

    Returns
    -------
    numpy.ndarray
        [-] aerodynamic damping ratios (positive = stabilising), shape (n_modes,).
    """
    m, _, k = _structural_matrices(structure)
    transfer = _as_transfer(self_excited, k.shape[0])
    w2, phi = _undamped_modes(m, k)
    omega = np.sqrt(w2)
    if transfer is None:
        return np.zeros_like(omega)
    q = transfer(omega)
    qn = np.einsum("in,fij,jn->fn", phi, q, phi)[np.arange(omega.size), np.arange(omega.size)]
    return -qn.imag / (2 * omega**2)


# ---------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FlutterResult:
    """Aeroelastic modes against mean wind speed and the critical (flutter) condition.

    Attributes
    ----------
    method : str
        ``"pk"`` or ``"state-space"``.
    speeds : numpy.ndarray
        [m/s] mean wind speeds of the sweep, shape (n_U,).
    eigenvalues : numpy.ndarray
        [1/s] tracked roots λ = σ + iω_d of each branch, shape (n_U, n_branches); branch j
        continues structural mode j.
    shapes : numpy.ndarray
        Complex modal-coordinate shapes, shape (n_U, n_modes, n_branches).
    critical_speed : float or None
        [m/s] lowest speed where a branch's damping crosses zero inside the sweep; ``None`` when
        the system is stable over the whole sweep (or already unstable at its first speed, see
        ``note``).
    critical_frequency : float or None
        [Hz] frequency of the critical root (0 for divergence).
    critical_mode : numpy.ndarray or None
        Complex modal-coordinate shape of the critical root, shape (n_modes,).
    critical_branch : int or None
        Index of the branch (structural mode, 0-based) that goes unstable.
    kind : str or None
        ``"flutter"`` (oscillatory) or ``"divergence"`` (the critical root is real).
    note : str
        Diagnostics (e.g. "unstable at the first speed").
    """

    method: str
    speeds: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    critical_speed: float | None
    critical_frequency: float | None
    critical_mode: np.ndarray | None
    critical_branch: int | None
    kind: str | None
    note: str = ""
    iterations: np.ndarray | None = field(default=None, repr=False)

    @property
    def frequencies(self) -> np.ndarray:
        """[Hz] branch frequencies Im λ / 2π, shape (n_U, n_branches)."""
        return self.eigenvalues.imag / (2 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """[-] branch damping ratios -Re λ / |λ|, shape (n_U, n_branches)."""
        return _damping_ratio(self.eigenvalues)

    def summary(self) -> str:
        """Critical condition and a compact table of the branches at the first and last speed."""
        lines = [f"FlutterResult ({self.method}), U = {self.speeds[0]:g} … {self.speeds[-1]:g} m/s"]
        if self.critical_speed is None:
            lines.append(f"  no critical speed in the sweep. {self.note}".rstrip())
        else:
            lines.append(
                f"  {self.kind} at U_cr = {self.critical_speed:.4f} m/s, "
                f"f_cr = {self.critical_frequency:.5f} Hz, branch {self.critical_branch + 1}"
            )
        lines.append(
            f"{'branch':>6} {'f(U0) [Hz]':>11} {'z(U0) [%]':>10} "
            f"{'f(U1) [Hz]':>11} {'z(U1) [%]':>10}"
        )
        f, z = self.frequencies, 100 * self.damping_ratios
        for j in range(self.eigenvalues.shape[1]):
            lines.append(
                f"{j + 1:>6} {f[0, j]:11.5f} {z[0, j]:10.4f} {f[-1, j]:11.5f} {z[-1, j]:10.4f}"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary (speeds, branch frequencies and damping, critical values)."""
        return {
            "method": self.method,
            "critical_speed_m_s": self.critical_speed,
            "critical_frequency_hz": self.critical_frequency,
            "critical_branch": self.critical_branch,
            "kind": self.kind,
            "speeds_m_s": self.speeds.tolist(),
            "frequencies_hz": self.frequencies.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "note": self.note,
        }

    def plot_damping(self, ax=None, *, branches: Sequence[int] | None = None, **kwargs):
        """Damping ratio [%] of each branch against U, with the critical speed marked."""
        ax = _axes(ax)
        idx = range(self.eigenvalues.shape[1]) if branches is None else branches
        for j in idx:
            ax.plot(self.speeds, 100 * self.damping_ratios[:, j], label=f"mode {j + 1}", **kwargs)
        ax.axhline(0.0, color="k", lw=0.8)
        if self.critical_speed is not None:
            ax.axvline(
                self.critical_speed,
                color="r",
                ls="--",
                lw=0.8,
                label=f"U_cr = {self.critical_speed:.1f} m/s",
            )
        ax.set_xlabel("U [m/s]")
        ax.set_ylabel("damping ratio [%]")
        ax.legend(fontsize="small")
        return ax

    def plot_frequency(self, ax=None, *, branches: Sequence[int] | None = None, **kwargs):
        """Frequency [Hz] of each branch against U, with the critical point marked."""
        ax = _axes(ax)
        idx = range(self.eigenvalues.shape[1]) if branches is None else branches
        for j in idx:
            ax.plot(self.speeds, self.frequencies[:, j], label=f"mode {j + 1}", **kwargs)
        if self.critical_speed is not None:
            ax.plot([self.critical_speed], [self.critical_frequency], "ro")
        ax.set_xlabel("U [m/s]")
        ax.set_ylabel("frequency [Hz]")
        return ax

    def plot(self, axes=None, *, branches: Sequence[int] | None = None):
        """Frequency and damping against U on two axes (created when ``axes`` is None)."""
        if axes is None:
            import matplotlib.pyplot as plt

            _, axes = plt.subplots(2, 1, sharex=True, figsize=(6, 6))
        self.plot_frequency(axes[0], branches=branches)
        self.plot_damping(axes[1], branches=branches)
        return axes


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def _kind(lam: complex, omega_scale: float) -> str:
    return "divergence" if abs(lam.imag) < 1e-6 * omega_scale else "flutter"


# ---------------------------------------------------------------------------------------------
# p-k sweep
# ---------------------------------------------------------------------------------------------
@_summarised_extrapolation("pk_flutter")
def pk_flutter(
    structure: Any,
    self_excited: Callable[[float], Any],
    speeds: Sequence[float] | np.ndarray,
    *,
    branches: Sequence[int] | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
    xtol: float = 1e-9,
    refine: bool = True,
) -> FlutterResult:
    """Multimode flutter by p-k iteration with a frequency-dependent self-excited operator.

    Each branch starts at a structural mode at ``speeds[0]`` and is continued speed by speed,
    the converged root at one speed seeding the next (shape and eigenvalue proximity select the
    root, see the module docstring). The first interval where a branch's damping ratio changes
    sign from positive to negative brackets the critical speed, which is refined with
    :func:`scipy.optimize.brentq` on that branch's damping.

    Parameters
    ----------
    structure : ModalModel or tuple of numpy.ndarray
        The structure, or its modal (mass, damping, stiffness) matrices, each (n_modes, n_modes).
    self_excited : callable
        Factory ``U [m/s] -> model`` where the model is ``None``, an object with
        ``.transfer(omega)`` or a callable ``omega [rad/s] -> Q_se (n_f, n_modes, n_modes)``.
    speeds : array_like
        [m/s] strictly increasing speeds, shape (n_U,). The grid must be fine enough for the
        branches to be followed (a few % steps are usually fine) and to bracket the crossing.
    branches : sequence of int, optional
        0-based structural modes to follow (default: all).
    tol : float
        [-] relative tolerance of the frequency iteration at each speed.
    max_iter : int
        Iteration limit per root.
    xtol : float
        [-] relative tolerance of the critical speed.
    refine : bool
        Refine the crossing by Brent's method (otherwise ``critical_speed`` is the linear
        interpolation of the damping between the bracketing speeds).

    Returns
    -------
    FlutterResult
    """
    m, c, k = _structural_matrices(structure)
    n = k.shape[0]
    u = _speeds(speeds)
    positive("tol", tol)
    positive_int("max_iter", max_iter)
    lam0, vec0 = _structural_modes(m, c, k)
    br = list(range(n)) if branches is None else [int(b) for b in branches]
    if not br or any(b < 0 or b >= n for b in br):
        raise ConfigurationError(expected_given("branches", f"indices in 0..{n - 1}", branches))
    omega_scale = float(np.min(np.abs(lam0)))
    floor = 1e-6 * omega_scale

    def solver(U: float) -> _PK:
        return _PK(
            m, c, k, _as_transfer(self_excited(float(U)), n, "self_excited(U)"), omega_floor=floor
        )

    lam = np.empty((u.size, len(br)), dtype=complex)
    vec = np.empty((u.size, n, len(br)), dtype=complex)
    its = np.empty((u.size, len(br)), dtype=int)
    ref_lam = lam0[br].copy()
    ref_vec = [vec0[:, b] for b in br]
    for i, U in enumerate(u):
        lam[i], vec[i], its[i] = _pk_all(solver(U), ref_lam, ref_vec, tol=tol, max_iter=max_iter)
        ref_lam, ref_vec = lam[i].copy(), list(vec[i].T)
    zeta = _damping_ratio(lam)

    crit = None, None, None, None, None
    note = ""
    if np.any(zeta[0] < 0):
        note = f"unstable already at the first speed {u[0]:g} m/s"
    else:
        found = []
        for jj in range(len(br)):
            neg = np.flatnonzero(zeta[:, jj] < 0)
            if neg.size:
                found.append((neg[0], jj))
        if found:
            i1 = min(i for i, _ in found)
            best = None
            for i, jj in found:
                if i != i1:
                    continue
                lam_a, vec_a = lam[i1 - 1, jj], vec[i1 - 1, :, jj]

                def branch(U, lam_a=lam_a, vec_a=vec_a):
                    return solver(U).track(lam_a, vec_a, tol=tol, max_iter=max_iter)

                ua, ub = u[i1 - 1], u[i1]
                if refine:
                    U_cr = brentq(
                        lambda U: _damping_ratio(branch(U)[0]),
                        ua,
                        ub,
                        xtol=xtol * ub,
                        rtol=4 * np.finfo(float).eps,
                    )
                else:
                    za, zb = zeta[i1 - 1, jj], zeta[i1, jj]
                    U_cr = ua + (ub - ua) * za / (za - zb)
                l_cr, v_cr, _ = branch(U_cr)
                if best is None or U_cr < best[0]:
                    best = (
                        float(U_cr),
                        float(abs(l_cr.imag)) / (2 * np.pi),
                        v_cr,
                        br[jj],
                        _kind(l_cr, omega_scale),
                    )
            crit = best
    return FlutterResult("pk", u, lam, vec, *crit, note=note, iterations=its)


# ---------------------------------------------------------------------------------------------
# state-space sweep (rational-function models)
# ---------------------------------------------------------------------------------------------
def state_space_flutter(
    structure: Any,
    self_excited: Callable[[float], Any],
    speeds: Sequence[float] | np.ndarray,
    *,
    xtol: float = 1e-9,
    refine: bool = True,
) -> FlutterResult:
    """Critical speed from the eigenvalues of the rational-function (RFA) state-space model.

    At each speed the factory's :class:`~torchbuffet.aero.self_excited.LinearSelfExcited`
    provides the first-order state matrix A(U) of (q, q̇, lag states); every eigenvalue is exact,
    lag-state roots included. The stability margin g(U) = max Re λ(A(U)) is bracketed on the
    speed grid and its zero refined by :func:`scipy.optimize.brentq`. The structural branches are
    tracked for the damping/frequency-vs-speed plot by Hungarian matching of shapes.

    Parameters
    ----------
    structure : ModalModel or tuple of numpy.ndarray
        The structure, or its modal (mass, damping, stiffness) matrices.
    self_excited : callable
        Factory ``U [m/s] -> LinearSelfExcited`` (anything with ``.state_matrix(M, C, K)``).
        Lag rates λ_k = d_k U / B must be > 0, so start the sweep above U = 0.
    speeds : array_like
        [m/s] strictly increasing speeds, shape (n_U,).
    xtol : float
        [-] relative tolerance of the critical speed.
    refine : bool
        Refine the crossing by Brent's method (otherwise linear interpolation of g).

    Returns
    -------
    FlutterResult
    """
    m, c, k = _structural_matrices(structure)
    n = k.shape[0]
    u = _speeds(speeds)
    lam0, vec0 = _structural_modes(m, c, k)
    omega_scale = float(np.min(np.abs(lam0)))

    def eig(U: float):
        op = self_excited(float(U))
        if not hasattr(op, "state_matrix"):
            raise ConfigurationError(
                expected_given("self_excited(U)", "an object with .state_matrix(M, C, K)", op)
            )
        a = np.asarray(op.state_matrix(m, c, k))
        lam_all, vec_all = np.linalg.eig(a)
        return lam_all, vec_all[:n]

    lam = np.empty((u.size, n), dtype=complex)
    vec = np.empty((u.size, n, n), dtype=complex)
    g = np.empty(u.size)
    ref_lam, ref_vec = lam0.copy(), list(vec0.T)
    for i, U in enumerate(u):
        lam_all, vec_all = eig(U)
        g[i] = np.max(lam_all.real)
        lam[i], vec[i] = _assign(lam_all, vec_all, ref_lam, ref_vec)
        ref_lam, ref_vec = lam[i], list(vec[i].T)

    crit = None, None, None, None, None
    note = ""
    if g[0] >= 0:
        note = f"unstable already at the first speed {u[0]:g} m/s"
    elif np.any(g >= 0):
        i1 = int(np.flatnonzero(g >= 0)[0])
        ua, ub = u[i1 - 1], u[i1]
        if refine:
            U_cr = brentq(
                lambda U: float(np.max(eig(U)[0].real)),
                ua,
                ub,
                xtol=xtol * ub,
                rtol=4 * np.finfo(float).eps,
            )
        else:
            U_cr = ua + (ub - ua) * g[i1 - 1] / (g[i1 - 1] - g[i1])
        lam_all, vec_all = eig(U_cr)
        j = int(np.argmax(lam_all.real))
        l_cr, v_cr = lam_all[j], _unit(vec_all[:, j])
        if l_cr.imag < 0:
            l_cr, v_cr = l_cr.conjugate(), _unit(v_cr.conj())
        mac = np.array([_mac(vec[i1 - 1, :, [b]].T, v_cr)[0] for b in range(n)])
        crit = (
            float(U_cr),
            float(abs(l_cr.imag)) / (2 * np.pi),
            v_cr,
            int(np.argmax(mac)),
            _kind(l_cr, omega_scale),
        )
    return FlutterResult("state-space", u, lam, vec, *crit, note=note)


# ---------------------------------------------------------------------------------------------
# divergence
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DivergenceResult:
    """Torsional (static) divergence.

    Attributes
    ----------
    speed : float or None
        [m/s] divergence speed, ``None`` if none was found (no positive real root, or none within
        the speed grid).
    mode : numpy.ndarray or None
        Modal-coordinate shape of the diverging deformation, shape (n_modes,).
    method : str
        ``"eigen"`` (K_ae = U² K_1) or ``"search"`` (bracketing of det(K - K_ae(U))).
    """

    speed: float | None
    mode: np.ndarray | None
    method: str

    def summary(self) -> str:
        """One line."""
        if self.speed is None:
            return f"DivergenceResult ({self.method}): no divergence found"
        return f"DivergenceResult ({self.method}): U_div = {self.speed:.4f} m/s"


def divergence_speed(
    structure: Any,
    aero_stiffness: np.ndarray | Callable[[float], Any],
    *,
    speeds: Sequence[float] | np.ndarray | None = None,
    xtol: float = 1e-10,
) -> DivergenceResult:
    """Static (torsional) divergence speed from the quasi-steady aeroelastic stiffness.

    Parameters
    ----------
    structure : ModalModel or tuple of numpy.ndarray
        The structure, or its modal (mass, damping, stiffness) matrices.
    aero_stiffness : numpy.ndarray or callable
        Either K_1 = K_ae / U², the quasi-steady modal aeroelastic stiffness per squared speed
        [modal force per modal displacement per (m/s)²], shape (n_modes, n_modes) — then the
        smallest positive real root U² of det(K - U² K_1) = 0 is found from the generalised
        eigenproblem K x = U² K_1 x (:func:`scipy.linalg.eig`); or a factory
        ``U -> self-excited model`` whose static stiffness Re Q_se(ω = 0) is used, together with
        ``speeds``.
    speeds : array_like, optional
        [m/s] increasing speeds on which the first sign change of det[K⁻¹(K - Re Q_se(0; U))] is
        bracketed (factory form only); the root is refined by :func:`scipy.optimize.brentq`.
        A sign change of this determinant is a real eigenvalue of K - K_ae crossing zero;
        complex pairs do not change its sign.
    xtol : float
        [-] relative tolerance of the refined speed (factory form).

    Returns
    -------
    DivergenceResult

    Notes
    -----
    For a 1-DOF torsional section with M_x = ½ρU²B² C'_M θ (C'_M per radian of nose-up angle,
    B² reference, ARCHITECTURE sign convention) this gives U_div = sqrt(2 k_θ / (ρ B² C'_M)).
    """
    _, _, k = _structural_matrices(structure)
    n = k.shape[0]
    if not callable(aero_stiffness):
        k1 = finite_array("aero_stiffness (K_ae / U²)", aero_stiffness, ndim=2)
        check_shape("aero_stiffness (K_ae / U²)", k1, (n, n))
        mu, vecs = scipy.linalg.eig(k, k1)
        ok = np.isfinite(mu) & (np.abs(mu.imag) <= 1e-9 * np.abs(mu)) & (mu.real > 0)
        if not np.any(ok):
            return DivergenceResult(None, None, "eigen")
        idx = np.flatnonzero(ok)
        j = idx[np.argmin(mu.real[idx])]
        return DivergenceResult(float(np.sqrt(mu.real[j])), _unit(vecs[:, j]), "eigen")
    if speeds is None:
        raise ConfigurationError(
            expected_given("speeds [m/s]", "a speed grid when aero_stiffness is a factory", None)
        )
    u = _speeds(speeds, min_len=2)
    k_inv = np.linalg.inv(k)

    def static(U: float) -> np.ndarray:
        tr = _as_transfer(aero_stiffness(float(U)), n, "aero_stiffness(U)")
        return k if tr is None else k - tr(np.array([0.0]))[0].real

    def margin(U: float) -> float:
        return float(np.linalg.det(k_inv @ static(U)))

    g = np.array([margin(U) for U in u])
    if g[0] <= 0:
        warnings.warn(
            f"divergence_speed: already statically unstable at U = {u[0]:g} m/s", stacklevel=2
        )
        return DivergenceResult(None, None, "search")
    neg = np.flatnonzero(g <= 0)
    if neg.size == 0:
        return DivergenceResult(None, None, "search")
    ua, ub = u[neg[0] - 1], u[neg[0]]
    U_d = brentq(margin, ua, ub, xtol=xtol * ub, rtol=4 * np.finfo(float).eps)
    w, v = np.linalg.eig(k_inv @ static(U_d))
    return DivergenceResult(float(U_d), _unit(v[:, int(np.argmin(np.abs(w)))]), "search")


# ---------------------------------------------------------------------------------------------
# Selberg
# ---------------------------------------------------------------------------------------------
def selberg_flutter_speed(
    width: float,
    mass: float,
    inertia: float,
    f_vertical: float,
    f_torsional: float,
    *,
    rho: float = 1.225,
) -> float:
    """Selberg's estimate of the classical (flat-plate) flutter speed of a bridge deck.

    U_cr ≈ 0.6 B ω_θ sqrt{[1 - (f_h / f_θ)²] sqrt(m I) / (ρ B³)}, with ω_θ = 2π f_θ.

    Fitted to Theodorsen flat-plate theory with the mass centre at the elastic axis at mid-chord
    and no structural damping; it is accurate to a few per cent for f_θ / f_h ≳ 1.5 and bridge
    mass ratios, and says nothing about bluff sections.

    Parameters
    ----------
    width : float
        [m] deck width B (chord).
    mass : float
        [kg/m] mass per unit length m.
    inertia : float
        [kg m²/m] mass moment of inertia per unit length I.
    f_vertical, f_torsional : float
        [Hz] vertical (heave) and torsional natural frequencies, f_torsional > f_vertical.
    rho : float
        [kg/m³] air density.

    Returns
    -------
    float
        [m/s] critical speed.

    References
    ----------
    Selberg (1961); Strømmen (2010), Ch. 7 — see the module references.
    """
    b = positive("width [m]", width)
    m = positive("mass [kg/m]", mass)
    i = positive("inertia [kg m²/m]", inertia)
    fh = positive("f_vertical [Hz]", f_vertical)
    ft = positive("f_torsional [Hz]", f_torsional)
    rho = positive("rho [kg/m³]", rho)
    if ft <= fh:
        raise ConfigurationError(
            expected_given("f_torsional [Hz]", f"a value > f_vertical = {fh:g}", ft)
        )
    return (
        0.6
        * b
        * 2
        * math.pi
        * ft
        * math.sqrt((1 - (fh / ft) ** 2) * math.sqrt(m * i) / (rho * b**3))
    )


# ---------------------------------------------------------------------------------------------
# self-excited models by name (frequency-domain analysis and flutter sweeps)
# ---------------------------------------------------------------------------------------------
#: Registry of the self-excited models the frequency-domain analysis accepts by name: name ->
#: builder ``(modal, section, U, **options) -> operator with .transfer(omega)``.
SELF_EXCITED_MODELS = Registry("frequency-domain self-excited model")


@SELF_EXCITED_MODELS.register("none")
def _build_none(modal, section, U, **options):
    """No self-excited forces (the aerodynamics package's zero operator, which keeps U)."""
    return build_self_excited("none", modal, section, U, **options)


@SELF_EXCITED_MODELS.register("quasi_steady", "quasi-steady", "qs")
def _build_quasi_steady(modal, section, U, **options):
    """Quasi-steady strip theory (thesis case 1): :func:`~torchbuffet.aero.self_excited.
    build_quasi_steady` (options ``discretisation``, ``lateral``, ``rayleigh_beta``, ...)."""
    return build_self_excited("quasi_steady", modal, section, U, **options)


@SELF_EXCITED_MODELS.register("rational", "rfa", "lin")
def _build_rational(modal, section, U, **options):
    """Lin's rational model (thesis case 2): :func:`~torchbuffet.aero.self_excited.
    build_rational` (options ``rfa`` or ``derivatives`` + ``fit_options``, ``pairs``, ...)."""
    return build_self_excited("rational", modal, section, U, **options)


@SELF_EXCITED_MODELS.register("tabulated", "flutter_derivatives", "derivatives")
def _build_tabulated(modal, section, U, *, derivatives=None, **options):
    """Flutter derivatives used directly at every ω (K = ωB/U):
    :func:`~torchbuffet.aero.self_excited.frequency_domain_operator` (options ``pairs``,
    ``discretisation``, ``lateral``). ``derivatives`` (a FlutterDerivatives source) is required."""
    if derivatives is None:
        raise ConfigurationError(
            expected_given(
                "derivatives for the 'tabulated' model",
                "a FlutterDerivatives source, e.g. qingzhou_flutter_derivatives(0.0)",
                None,
            )
        )
    reject_unknown("self-excited model 'tabulated'", options, _TABULATED_OPTIONS)
    return frequency_domain_operator(modal, section, U, derivatives, **options)


_TABULATED_OPTIONS = ("pairs", "discretisation", "lateral")


def self_excited_operator(name: str | Callable, modal: Any, section: Any, U: float, **options):
    """A self-excited operator at one mean wind speed, by model name.

    Parameters
    ----------
    name : str or callable
        ``"none"``, ``"quasi_steady"``, ``"rational"`` (a fitted RFA, thesis case 2) or
        ``"tabulated"`` (flutter derivatives evaluated at every frequency, e.g. the Appendix 2
        tables), see :data:`SELF_EXCITED_MODELS`; or a user builder
        ``(modal, section, U, **options) -> operator``.
    modal : ModalModel
        The structure.
    section : SectionAero
        The deck section (B, ρ, static coefficients).
    U : float
        [m/s] mean wind speed.
    **options
        Options of the model's builder (unknown ones raise
        :class:`~torchbuffet.errors.ConfigurationError`).

    Returns
    -------
    LinearSelfExcited or FrequencyDomainSelfExcited
        An object with ``.transfer(omega)``; the ``LinearSelfExcited`` models also have a state
        matrix (exact eigenvalues).
    """
    return SELF_EXCITED_MODELS.build(name, modal, section, U, **options)


def self_excited_factory(
    name: str | Callable, modal: Any, section: Any, **options
) -> Callable[[float], Any]:
    """A factory ``U [m/s] -> operator`` for speed sweeps (:func:`pk_flutter`,
    :func:`state_space_flutter`, :func:`divergence_speed`).

    The same as calling :func:`self_excited_operator` at each speed, except that a
    ``"rational"`` model given ``derivatives`` (and optional ``fit_options``) is fitted once here
    rather than at every speed (the RFA is speed-independent).

    Parameters
    ----------
    name, modal, section, **options
        As for :func:`self_excited_operator`.
    """
    builder = SELF_EXCITED_MODELS.resolve(name)
    if builder is _build_rational and options.get("rfa") is None and "derivatives" in options:
        opts = dict(options)
        rfa = fit_rational(opts.pop("derivatives"), **(opts.pop("fit_options", None) or {}))
        options = {**opts, "rfa": rfa}

    def factory(U: float):
        return self_excited_operator(builder, modal, section, U, **options)

    return factory
