"""Self-excited (motion-induced) aerodynamic forces as modal operators.

The time-domain integrator and the frequency-domain analysis both consume a
:class:`LinearSelfExcited`, the modal form of a linear self-excited force model at one mean wind
speed U::

    f_se(t) = K_ae q + C_ae q̇ + M_ae q̈ + Σ_k A_k y_k,      ẏ_k = -λ_k y_k + q̇,

where q (n_modes,) are the modal coordinates, f_se is the modal force (the projection Φᵀ F_se of
the deck forces with the tributary lengths), and y_k (n_modes,) are the lag (aerodynamic memory)
states of the rational-function model, one set per distinct lag rate λ_k = d_k U / B [1/s].

The sign follows the thesis's Eq. (5.12): f_se is the force *on* the structure, so the equation of
motion is ``M q̈ + (C - C_ae) q̇ + (K - K_ae) q - M_ae q̈ - Σ A_k y_k = f_b``.

In the frequency domain (q = q̂ e^{iωt}) the operator is

    Q_se(ω) = K_ae + iω C_ae - ω² M_ae + Σ_k A_k iω / (iω + λ_k),

which :meth:`LinearSelfExcited.transfer` returns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import check_shape, finite_array, nonnegative
from ..errors import ConfigurationError, expected_given

__all__ = ["LinearSelfExcited"]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class LinearSelfExcited:
    """Linear modal self-excited force operator at one mean wind speed.

    Parameters
    ----------
    U : float
        [m/s] mean wind speed the operator was built for.
    stiffness : array_like
        K_ae, modal aeroelastic stiffness, shape (n_modes, n_modes) (force per modal coordinate).
    damping : array_like
        C_ae, modal aeroelastic damping, shape (n_modes, n_modes).
    mass : array_like, optional
        M_ae, modal apparent (added) mass of Roger's (iK)² term, shape (n_modes, n_modes).
        Default zero.
    lag_rates : array_like, optional
        [1/s] λ_k = d_k U / B > 0 of the lag states, shape (n_lag,). Default: no lag states.
    lag_gains : array_like, optional
        A_k, shape (n_lag, n_modes, n_modes).
    model : str, optional
        Name of the model that built the operator (``"none"``, ``"quasi_steady"``, ``"rational"``).
    """

    U: float
    stiffness: np.ndarray
    damping: np.ndarray
    mass: np.ndarray | None = None
    lag_rates: np.ndarray | None = None
    lag_gains: np.ndarray | None = None
    model: str = ""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        nonnegative("U [m/s] mean wind speed", self.U)
        k = finite_array("stiffness (K_ae)", self.stiffness, ndim=2)
        n = k.shape[0]
        check_shape("stiffness (K_ae)", k, (n, n))
        c = finite_array("damping (C_ae)", self.damping, ndim=2)
        check_shape("damping (C_ae)", c, (n, n))
        m = np.zeros((n, n)) if self.mass is None else finite_array("mass (M_ae)", self.mass)
        check_shape("mass (M_ae)", m, (n, n))
        lam = np.zeros(0) if self.lag_rates is None else finite_array("lag_rates", self.lag_rates)
        lam = lam.reshape(-1)
        if np.any(lam <= 0):
            raise ConfigurationError(
                expected_given("lag_rates [1/s]", "values > 0 (stable lag states)", lam)
            )
        gains = (
            np.zeros((0, n, n))
            if self.lag_gains is None
            else finite_array("lag_gains (A_k)", self.lag_gains, ndim=3)
        )
        check_shape("lag_gains (A_k)", gains, (lam.size, n, n))
        set_(self, "U", float(self.U))
        set_(self, "stiffness", _frozen(k))
        set_(self, "damping", _frozen(c))
        set_(self, "mass", _frozen(m))
        set_(self, "lag_rates", _frozen(lam))
        set_(self, "lag_gains", _frozen(gains))

    @property
    def n_modes(self) -> int:
        """Number of modal coordinates."""
        return int(self.stiffness.shape[0])

    @property
    def n_lag(self) -> int:
        """Number of lag-state sets (each has n_modes states)."""
        return int(self.lag_rates.size)

    def transfer(self, omega: np.ndarray | float) -> np.ndarray:
        """Frequency-domain operator Q_se(ω), shape (n_f, n_modes, n_modes), complex.

        Parameters
        ----------
        omega : array_like
            [rad/s] circular frequencies, shape (n_f,).
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))[:, None, None]
        q = self.stiffness + 1j * w * self.damping - w**2 * self.mass
        for lam, a in zip(self.lag_rates, self.lag_gains):
            q = q + a * (1j * w / (1j * w + lam))
        return q

    def state_matrix(
        self, mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray
    ) -> np.ndarray:
        """First-order state matrix of the coupled aeroelastic system.

        For the structural modal matrices M, C, K the state x = (q, q̇, y_1, ..., y_n_lag) obeys
        ẋ = A x with::

            (M - M_ae) q̈ = -(C - C_ae) q̇ - (K - K_ae) q + Σ_k A_k y_k
            ẏ_k = q̇ - λ_k y_k

        Its eigenvalues give the aeroelastic modal damping and frequencies; an eigenvalue with a
        positive real part means flutter (or divergence) at this speed.

        Returns
        -------
        numpy.ndarray
            A, shape (n_s, n_s) with n_s = (2 + n_lag) n_modes.
        """
        n = self.n_modes
        for nm, mat in (("mass", mass), ("damping", damping), ("stiffness", stiffness)):
            check_shape(f"structural {nm} matrix", np.asarray(mat), (n, n))
        m_eff = np.asarray(mass, dtype=float) - self.mass
        minv = np.linalg.inv(m_eff)
        ns = (2 + self.n_lag) * n
        a = np.zeros((ns, ns))
        a[:n, n : 2 * n] = np.eye(n)
        a[n : 2 * n, :n] = -minv @ (np.asarray(stiffness, dtype=float) - self.stiffness)
        a[n : 2 * n, n : 2 * n] = -minv @ (np.asarray(damping, dtype=float) - self.damping)
        for k, (lam, gain) in enumerate(zip(self.lag_rates, self.lag_gains)):
            s = slice((2 + k) * n, (3 + k) * n)
            a[n : 2 * n, s] = minv @ gain
            a[s, n : 2 * n] = np.eye(n)
            a[s, s] = -lam * np.eye(n)
        return a
