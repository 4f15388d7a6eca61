"""Buffeting loads: quasi-steady forces from turbulence, aerodynamic admittance, modal influence.

Conventions
-----------
Turbulence u (along the mean wind, +y) and w (vertical, +z) [m/s] at the load points; forces per
unit length (F_y, F_z, M_x) as in :mod:`torchbuffet.aero.section`, where the (3, 2) buffeting
coefficient matrix C_b is derived (thesis Eqs. 5.3/5.4 with ERRATA 3 and 5)::

    F_b = ½ρU C_b (u, w)ᵀ

Modal buffeting force of mode n: f_n = Σ_i ℓ_i Σ_r φ_r,n(x_i) F_b,r(x_i) = (G_u u + G_w w)_n
with the tributary lengths ℓ_i of the ModalModel (:func:`modal_buffeting_matrices`).

Aerodynamic admittance
----------------------
In the frequency domain each entry of C_b may be multiplied by an admittance χ_ru(f), χ_rw(f)
(Eq. 5.4b). The thesis takes χ = 1. The :data:`ADMITTANCE` registry holds:

========== ======================================= ===================================
name       definition                              returns
========== ======================================= ===================================
unity      χ = 1                                   complex χ (exact, zero phase)
sears      exact Sears function S(k), k = πfB/U    complex χ (amplitude and phase)
liepmann   |χ|² = 1/(1 + 2πk), k = πfB/U           |χ|² model; χ = sqrt(|χ|²), zero phase
davenport  |χ|² = 2(x - 1 + e^(-x))/x², x = c fB/U  |χ|² model; χ = sqrt(|χ|²), zero phase
========== ======================================= ===================================

Every admittance object is called as ``chi(f, U, B) -> complex χ`` with f [Hz] (any shape), U
[m/s] (scalar or broadcastable) and B [m], and has ``.squared(f, U, B) -> |χ|²`` (real) and
``.has_phase`` (False for the |χ|²-only models, whose χ is the real root). A user callable with the
signature ``(f, U, B) -> complex χ`` is accepted wherever a name is. k = ωb/U = πfB/U is the
reduced frequency on the semi-chord b = B/2 (Sears's and Liepmann's variable).

The exact Sears function referred to the mid-chord is S(k) = [J0(k) - iJ1(k)] C(k) + iJ1(k) with
Theodorsen's C(k) (time factor e^(iωt)). Referred to the leading edge it is S(k) e^(-ik), whose
phase stays bounded (→ -π/4); only that form is causal, and it is the one that
:class:`SearsFilter` approximates by a rational transfer function for the time domain. For one
mean speed along the deck the reference point only shifts every load point's force by the same
delay b/U, so spectra and cross-spectra (the |χ|² and χ_i χ_j*) do not depend on it.

References
----------
Sears, W. R. (1941), J. Aeronaut. Sci. 8. Liepmann, H. W. (1952), J. Aeronaut. Sci. 19.
Davenport, A. G. (1962), Proc. ICE 23. Thesis Eqs. (5.2)-(5.4).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.special as sp
import torch
from scipy.optimize import least_squares

from .._checks import check_shape, finite_array, positive, positive_int
from .._registry import Registry
from ..errors import ConfigurationError, ShapeError, expected_given
from .flutter_derivatives import theodorsen_circulation
from .section import SectionAero, buffeting_coefficient_matrix, mean_forces

__all__ = [
    "ADMITTANCE",
    "ADMITTANCE_KEYS",
    "DavenportAdmittance",
    "LiepmannAdmittance",
    "SearsAdmittance",
    "SearsFilter",
    "UnityAdmittance",
    "UserAdmittance",
    "admittance",
    "buffeting_forces",
    "modal_buffeting_matrices",
    "modal_buffeting_transfer",
    "modal_mean_forces",
    "sears_function",
    "time_domain_admittance",
]

#: Registry of admittance classes; instantiate with :func:`admittance`.
ADMITTANCE = Registry("aerodynamic admittance")

#: Keys of a per-entry admittance mapping: force (D, L, M) x turbulence component (u, w).
ADMITTANCE_KEYS = ("Du", "Dw", "Lu", "Lw", "Mu", "Mw")


def _freq(f) -> np.ndarray:
    f = np.asarray(f, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ConfigurationError(expected_given("f [Hz] frequencies", "finite values >= 0", f))
    return f


def _speed(U) -> np.ndarray:
    u = np.asarray(U, dtype=float)
    if np.any(~np.isfinite(u)) or np.any(u <= 0):
        raise ConfigurationError(expected_given("U [m/s] mean wind speed", "finite values > 0", U))
    return u


def sears_function(k, *, reference: str = "mid_chord") -> np.ndarray:
    """Exact Sears function at semi-chord reduced frequencies k = ωb/U >= 0.

    Parameters
    ----------
    k : array_like
        [-] reduced frequency ωb/U, any shape.
    reference : {"mid_chord", "leading_edge"}
        Point where the gust phase is referred: S(k), or S(k) e^(-ik) (causal, module docstring).

    Returns
    -------
    numpy.ndarray
        Complex, shape of ``k``; S(0) = 1.
    """
    k = np.asarray(k, dtype=float)
    if reference not in ("mid_chord", "leading_edge"):
        raise ConfigurationError(
            expected_given("reference", "'mid_chord' or 'leading_edge'", reference)
        )
    flat = k.reshape(-1)
    c = theodorsen_circulation(flat)
    s = (sp.j0(flat) - 1j * sp.j1(flat)) * c + 1j * sp.j1(flat)
    if reference == "leading_edge":
        s = s * np.exp(-1j * flat)
    return s.reshape(k.shape)


# ---------------------------------------------------------------------- admittance models
@ADMITTANCE.register("unity", "none", "one")
@dataclass(frozen=True)
class UnityAdmittance:
    """χ = 1 (the thesis's choice, Section 5.2.2)."""

    has_phase: bool = True

    def __call__(self, f, U, B) -> np.ndarray:
        f = _freq(f)
        return np.ones(np.broadcast_shapes(f.shape, np.shape(U)), dtype=complex)

    def squared(self, f, U, B) -> np.ndarray:
        return np.abs(self(f, U, B)) ** 2


@ADMITTANCE.register("sears")
@dataclass(frozen=True)
class SearsAdmittance:
    """Exact Sears function χ = S(k), k = πfB/U (complex; ``reference`` as in
    :func:`sears_function`)."""

    reference: str = "mid_chord"
    has_phase: bool = True

    def __call__(self, f, U, B) -> np.ndarray:
        k = np.pi * _freq(f) * positive("B [m]", B) / _speed(U)
        return sears_function(k, reference=self.reference)

    def squared(self, f, U, B) -> np.ndarray:
        return np.abs(self(f, U, B)) ** 2


@ADMITTANCE.register("liepmann")
@dataclass(frozen=True)
class LiepmannAdmittance:
    """Liepmann's approximation of the Sears function, |χ|² = 1/(1 + 2πk), k = πfB/U.

    A |χ|² model: ``__call__`` returns the real root (zero phase).
    """

    has_phase: bool = False

    def squared(self, f, U, B) -> np.ndarray:
        k = np.pi * _freq(f) * positive("B [m]", B) / _speed(U)
        return 1.0 / (1.0 + 2 * np.pi * k)

    def __call__(self, f, U, B) -> np.ndarray:
        return np.sqrt(self.squared(f, U, B)).astype(complex)


@ADMITTANCE.register("davenport")
@dataclass(frozen=True)
class DavenportAdmittance:
    """Davenport's admittance |χ|² = 2(x - 1 + e^(-x))/x², x = c fB/U.

    Parameters
    ----------
    decay : float
        [-] the decay constant c (the exponential-coherence decay over the chord); default 7.

    A |χ|² model: ``__call__`` returns the real root (zero phase).
    """

    decay: float = 7.0
    has_phase: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "decay", positive("decay [-] Davenport constant", self.decay))

    def squared(self, f, U, B) -> np.ndarray:
        x = np.asarray(self.decay * _freq(f) * positive("B [m]", B) / _speed(U), dtype=float)
        out = np.empty(x.shape)
        small = x < 1e-3
        xs = x[small]
        out[small] = 1 - xs / 3 + xs**2 / 12  # series: the closed form cancels at small x
        xl = x[~small]
        out[~small] = 2 * (xl - 1 + np.exp(-xl)) / xl**2
        return out

    def __call__(self, f, U, B) -> np.ndarray:
        return np.sqrt(self.squared(f, U, B)).astype(complex)


@dataclass(frozen=True)
class UserAdmittance:
    """Wrap a user callable ``(f [Hz], U [m/s], B [m]) -> complex χ``."""

    function: Callable[..., np.ndarray]
    has_phase: bool = True

    def __call__(self, f, U, B) -> np.ndarray:
        out = np.asarray(self.function(_freq(f), U, B), dtype=complex)
        expected = np.broadcast_shapes(np.shape(f), np.shape(U))
        if out.shape != expected:
            raise ShapeError(f"user admittance: expected shape {expected}, got {out.shape}")
        return out

    def squared(self, f, U, B) -> np.ndarray:
        return np.abs(self(f, U, B)) ** 2


def admittance(spec="unity", **options):
    """Return an admittance object from a name, an admittance object, or a user callable.

    Parameters
    ----------
    spec : str, admittance object or callable
        A name of :data:`ADMITTANCE`, an object with ``__call__`` and ``squared``, or a callable
        ``(f [Hz], U [m/s], B [m]) -> complex χ``.
    **options
        Passed to the class (e.g. ``decay=8`` for Davenport, ``reference=`` for Sears).
    """
    if isinstance(spec, str):
        cls = ADMITTANCE.resolve(spec)
        try:
            return cls(**options)
        except TypeError as exc:
            raise ConfigurationError(
                f"admittance {spec!r}: bad option(s) {options}: {exc}"
            ) from exc
    if isinstance(spec, type) and hasattr(spec, "squared"):
        return spec(**options)
    if options:
        raise ConfigurationError(f"admittance options {sorted(options)} given with a non-name spec")
    if hasattr(spec, "squared") and callable(spec):
        return spec
    if callable(spec):
        return UserAdmittance(spec)
    return ADMITTANCE.resolve(spec)  # raises UnknownNameError


# ---------------------------------------------------------------------- time-domain Sears filter
@dataclass(frozen=True, eq=False)
class SearsFilter:
    """Rational (state-space) approximation of the leading-edge Sears function for the time domain.

    H(k) = a0 + Σ_j a_j β_j / (ik + β_j) with a0 = 1 - Σ a_j (so H(0) = 1) and k = ωb/U. The
    filtered gust is y = a0 w + Σ_j a_j z_j with ż_j = -λ_j (z_j - w), λ_j = β_j U / b [1/s],
    b = B/2. :meth:`apply` advances it with the exact update for a piecewise-linear input
    (the same scheme as ERRATA 10's lag states).

    Parameters
    ----------
    a : array_like
        [-] residues a_j, shape (n_poles,).
    beta : array_like
        [-] poles β_j > 0 in semi-chord reduced frequency, shape (n_poles,).
    k_range : (float, float)
        [-] band of k the filter was fitted over (for the record and :meth:`error`).
    """

    a: np.ndarray
    beta: np.ndarray
    k_range: tuple[float, float] = (1e-3, 5.0)
    #: The filter is also an admittance object (complex χ with phase) for the frequency domain.
    has_phase: ClassVar[bool] = True

    def __post_init__(self) -> None:
        a = finite_array("a (residues)", self.a).reshape(-1)
        b = finite_array("beta (poles)", self.beta).reshape(-1)
        if a.shape != b.shape or np.any(b <= 0):
            raise ConfigurationError(
                expected_given("SearsFilter (a, beta)", "equal lengths and beta > 0", (a, b))
            )
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "beta", b)

    @property
    def a0(self) -> float:
        """Direct (feed-through) term 1 - Σ a_j."""
        return float(1.0 - self.a.sum())

    @classmethod
    def fit(cls, n_poles: int = 3, *, k_range: tuple[float, float] = (1e-3, 5.0), n_k: int = 300):
        """Least-squares fit of H to S(k) e^(-ik) with relative complex error over ``k_range``.

        The start is the best of a deterministic grid of pole sets (log-spaced over the band),
        refined by :func:`scipy.optimize.least_squares` with β_j > 0.

        Parameters
        ----------
        n_poles : int
            Number of poles (default 3: |χ|² within about 9 % over k in [0.001, 5]).
        k_range : (float, float)
            [-] band of semi-chord reduced frequency.
        n_k : int
            Number of log-spaced fit points.
        """
        n = positive_int("n_poles", n_poles)
        lo, hi = (positive("k_range [-]", v) for v in k_range)
        if lo >= hi:
            raise ConfigurationError(expected_given("k_range", "k_min < k_max", k_range))
        k = np.geomspace(lo, hi, n_k)
        target = sears_function(k, reference="leading_edge")
        w = 1 / np.abs(target)

        def resid(p):
            h = cls._transfer(p[:n], p[n:], k)
            r = (h - target) * w
            return np.concatenate([r.real, r.imag])

        grid = np.geomspace(lo * 10, hi, n + 3)
        best = None
        for poles in itertools.combinations(grid, n):
            p0 = np.concatenate([np.full(n, 0.9 / n), np.array(poles)])
            sol = least_squares(
                resid,
                p0,
                bounds=(np.r_[[-5.0] * n, [lo / 10] * n], np.r_[[5.0] * n, [hi * 100] * n]),
            )
            if best is None or sol.cost < best.cost:
                best = sol
        order = np.argsort(best.x[n:])
        return cls(a=best.x[:n][order], beta=best.x[n:][order], k_range=(lo, hi))

    @staticmethod
    def _transfer(a, beta, k):
        ik = 1j * np.asarray(k, dtype=float)[..., None]
        return (1 - np.sum(a)) + np.sum(a * beta / (ik + beta), axis=-1)

    def transfer(self, k) -> np.ndarray:
        """H(k), complex, shape of ``k`` (semi-chord reduced frequency)."""
        return self._transfer(self.a, self.beta, k)

    def error(self, k=None) -> dict[str, float]:
        """Errors against the exact leading-edge Sears function over ``k`` (default: the fit band).

        Returns
        -------
        dict
            ``max_rel_error_chi2``: max | |H|² - |S|² | / |S|²; ``max_rel_error_complex``:
            max |H - S| / |S|; ``k_min``, ``k_max``.
        """
        if k is None:
            k = np.geomspace(*self.k_range, 400)
        k = np.asarray(k, dtype=float)
        s = sears_function(k, reference="leading_edge")
        h = self.transfer(k)
        return {
            "max_rel_error_chi2": float(
                np.max(np.abs(np.abs(h) ** 2 - np.abs(s) ** 2) / np.abs(s) ** 2)
            ),
            "max_rel_error_complex": float(np.max(np.abs(h - s) / np.abs(s))),
            "k_min": float(k.min()),
            "k_max": float(k.max()),
        }

    def __call__(self, f, U, B) -> np.ndarray:
        """The filter as an admittance: χ(f) = H(k), k = πfB/U (complex, shape of ``f``).

        Lets the frequency domain use exactly the rational transfer function the time domain
        integrates (``admittance=filt`` wherever an admittance is accepted).
        """
        k = np.pi * _freq(f) * positive("B [m]", B) / _speed(U)
        return self.transfer(k)

    def squared(self, f, U, B) -> np.ndarray:
        """|H|² at f [Hz] (see :meth:`__call__`)."""
        return np.abs(self(f, U, B)) ** 2

    def step_coefficients(self, dt: float, U: float, B: float):
        """Coefficients of the exact update for a piecewise-linear input, per pole.

        z_{n+1} = E z_n + c0 w_n + c1 w_{n+1} with E = e^(-λΔt), g = (1 - E)/(λΔt),
        c0 = g - E and c1 = 1 - g (E + c0 + c1 = 1: a constant input is passed unchanged).

        Returns
        -------
        E, c0, c1 : numpy.ndarray
            Each (n_poles,).
        """
        lam_dt = self.rates(U, B) * positive("dt [s]", dt)
        e = np.exp(-lam_dt)
        g = -np.expm1(-lam_dt) / lam_dt
        return e, g - e, 1.0 - g

    def discrete_transfer(self, f, dt: float, U: float, B: float) -> np.ndarray:
        """Transfer function of :meth:`apply` on the samples: y = H_d(z) w, z = e^(i2πfΔt).

        H_d(z) = a0 + Σ_j a_j (c0_j + c1_j z)/(z - E_j) (:meth:`step_coefficients`); it tends to
        H(k) as Δt → 0, with an O((ωΔt)²) error from the linear interpolation of the input.

        Parameters
        ----------
        f : array_like
            [Hz] frequencies, any shape.
        dt : float
            [s] sampling step of the input.
        U, B : float
            [m/s] mean speed and [m] deck width.

        Returns
        -------
        numpy.ndarray
            Complex, shape of ``f``; H_d(1) = 1.
        """
        f = _freq(f)
        e, c0, c1 = self.step_coefficients(dt, U, B)
        z = np.exp(2j * np.pi * f * dt)[..., None]
        return self.a0 + np.sum(self.a * (c0 + c1 * z) / (z - e), axis=-1)

    def rates(self, U: float, B: float) -> np.ndarray:
        """[1/s] λ_j = β_j U / (B/2), shape (n_poles,)."""
        return self.beta * positive("U [m/s]", U) / (positive("B [m]", B) / 2)

    def state_space(self, U: float, B: float):
        """Continuous state-space form (A, b, c, d): ż = A z + b w, y = c·z + d w.

        A = -diag(λ) [1/s], b = λ, c = a, d = a0; shapes (n, n), (n,), (n,), scalar.
        """
        lam = self.rates(U, B)
        return -np.diag(lam), lam.copy(), self.a.copy(), self.a0

    def apply(
        self,
        w: torch.Tensor,
        dt: float,
        U: float,
        B: float,
        *,
        state: torch.Tensor | None = None,
        w_prev: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Filter a gust history, exact for piecewise-linear input.

        Parameters
        ----------
        w : torch.Tensor
            [m/s] input, time-major, shape (n_t, *batch) (e.g. (n_t, batch, n_pts)).
        dt : float
            [s] time step.
        U, B : float
            [m/s] mean speed and [m] deck width.
        state : torch.Tensor, optional
            Filter states z at the sample before ``w[0]``, shape (*batch, n_poles); default: the
            steady state of a constant input ``w[0]`` (z_j = w[0]).
        w_prev : torch.Tensor, optional
            Input sample that goes with ``state``, shape (*batch); default ``w[0]``.

        Returns
        -------
        y : torch.Tensor
            [m/s] filtered input, shape of ``w``.
        state : torch.Tensor
            States after the last sample, shape (*batch, n_poles), for the next chunk (pass it
            with ``w_prev=w[-1]``).
        """
        e, c0, c1 = (
            torch.as_tensor(c, dtype=w.dtype, device=w.device)
            for c in self.step_coefficients(dt, U, B)
        )
        a = torch.as_tensor(self.a, dtype=w.dtype, device=w.device)
        n_p = self.a.size
        z = w[0].unsqueeze(-1).expand(*w.shape[1:], n_p).clone() if state is None else state
        if z.shape != (*w.shape[1:], n_p):
            raise ShapeError(expected_given("state", f"shape {(*w.shape[1:], n_p)}", z))
        prev = w[0] if w_prev is None else w_prev
        # Forcing of each step, c0 w_n + c1 w_{n+1}, for the whole chunk at once; the recursion
        # itself is a short loop of fused multiply-adds.
        w_ext = torch.cat([prev.unsqueeze(0), w], 0).unsqueeze(-1)  # (n_t + 1, *batch, 1)
        drive = c0 * w_ext[:-1] + c1 * w_ext[1:]  # (n_t, *batch, n_poles)
        states = torch.empty_like(drive)
        for n in range(w.shape[0]):
            z = torch.addcmul(drive[n], e, z)
            states[n] = z
        out = torch.matmul(states, a).add_(w, alpha=self.a0)
        return out, z


@functools.lru_cache(maxsize=8)
def _fitted_sears_filter(n_poles: int) -> SearsFilter:
    return SearsFilter.fit(n_poles)


def time_domain_admittance(spec=None, *, n_poles: int = 3) -> SearsFilter | None:
    """The admittance of a time-domain simulation: ``None`` (χ = 1) or a :class:`SearsFilter`.

    Parameters
    ----------
    spec : None, "unity", "sears" or SearsFilter
        ``None``/"unity"/"none"/"one": no filter; "sears": :meth:`SearsFilter.fit` with
        ``n_poles`` (fitted once per process); a :class:`SearsFilter`: used as given.
    n_poles : int, optional
        Poles of the fitted filter (default 3: |χ|² within 9 % of the exact Sears function).

    Raises
    ------
    ConfigurationError
        For other admittances: the |χ|²-only models (Liepmann, Davenport) and user callables have
        no causal state-space realisation here; use them in the frequency domain.
    """
    if spec is None or isinstance(spec, UnityAdmittance):
        return None
    if isinstance(spec, SearsFilter):
        return spec
    if isinstance(spec, str):
        name = spec.lower()
        if name in ("unity", "none", "one"):
            return None
        if name in ("sears", "sears_filter"):
            return _fitted_sears_filter(positive_int("n_poles", n_poles))
    raise ConfigurationError(
        expected_given(
            "time-domain admittance",
            "'unity', 'sears' (its rational filter) or a SearsFilter; liepmann, davenport and "
            "user callables are frequency-domain only",
            spec,
        )
    )


# ---------------------------------------------------------------------- forces
def buffeting_forces(
    section: SectionAero, U, u: torch.Tensor, w: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Linear quasi-steady buffeting forces per unit length, ``F_b = ½ρU C_b (u, w)ᵀ``.

    Parameters
    ----------
    section : SectionAero
    U : float or array_like
        [m/s] mean wind speed, scalar or shape (n_pts,) (broadcast against ``u``).
    u, w : torch.Tensor
        [m/s] turbulence at the load points, same shape, e.g. (batch, n_pts) or
        (n_t, batch, n_pts).

    Returns
    -------
    (F_y, F_z, M_x) : tuple of torch.Tensor
        [N/m, N/m, N m/m], each of the shape of ``u``.
    """
    if u.shape != w.shape:
        raise ShapeError(
            f"u and w: expected equal shapes, got {tuple(u.shape)} and {tuple(w.shape)}"
        )
    cb = torch.as_tensor(buffeting_coefficient_matrix(section), dtype=u.dtype, device=u.device)
    q = 0.5 * section.rho * torch.as_tensor(_speed(U), dtype=u.dtype, device=u.device)
    return tuple(q * (cb[r, 0] * u + cb[r, 1] * w) for r in range(3))


def _point_speeds(U, n_pts: int) -> np.ndarray:
    u = _speed(U)
    if u.ndim == 0:
        return np.full(n_pts, float(u))
    check_shape("U [m/s] mean wind speed at the load points", u, (n_pts,))
    return u


def modal_buffeting_matrices(section: SectionAero, modal, U) -> tuple[np.ndarray, np.ndarray]:
    """Modal buffeting influence matrices with unit admittance.

    The modal buffeting force is ``f_b = G_u u + G_w w`` for the turbulence u, w (n_pts,) at the
    load points, with ``G[n, i] = ℓ_i Σ_r φ_r,n(x_i) ½ρU_i C_b[r, c]``.

    Parameters
    ----------
    section : SectionAero
    modal : ModalModel
    U : float or array_like
        [m/s] mean wind speed, scalar or per load point, shape (n_pts,).

    Returns
    -------
    G_u, G_w : numpy.ndarray
        [N s/m per modal coordinate unit, i.e. modal force per m/s], each (n_modes, n_pts).
    """
    u = _point_speeds(U, modal.n_pts)
    cb = buffeting_coefficient_matrix(section)
    coef = 0.5 * section.rho * u[:, None, None] * cb  # (n_pts, 3, 2)
    g = np.einsum("i,irn,irc->cni", modal.tributary_lengths, modal.shapes, coef)
    return g[0], g[1]


def modal_buffeting_transfer(
    section: SectionAero, modal, U, f, *, admittance_spec="unity", **options
) -> tuple[np.ndarray, np.ndarray]:
    """Frequency-dependent modal buffeting matrices with aerodynamic admittance.

    ``f̂_b(f) = G_u(f) û(f) + G_w(f) ŵ(f)`` with
    ``G_c(f)[n, i] = ℓ_i Σ_r φ_r,n(x_i) ½ρU_i C_b[r, c] χ_rc(f; U_i)``.

    Parameters
    ----------
    section : SectionAero
    modal : ModalModel
    U : float or array_like
        [m/s] mean wind speed, scalar or shape (n_pts,).
    f : array_like
        [Hz] frequencies, shape (n_f,).
    admittance_spec : str, admittance object, callable or mapping
        One admittance for every entry, or a mapping from :data:`ADMITTANCE_KEYS`
        (``"Du"``, ``"Dw"``, ``"Lu"``, ``"Lw"``, ``"Mu"``, ``"Mw"``) to admittances (missing keys
        are unity). Default unity.
    **options
        Passed to :func:`admittance` when ``admittance_spec`` is a name.

    Returns
    -------
    G_u, G_w : numpy.ndarray
        Complex, each (n_f, n_modes, n_pts).
    """
    f = np.atleast_1d(_freq(f))
    u = _point_speeds(U, modal.n_pts)
    if isinstance(admittance_spec, Mapping):
        unknown = set(admittance_spec) - set(ADMITTANCE_KEYS)
        if unknown:
            raise ConfigurationError(
                expected_given("admittance keys", f"some of {ADMITTANCE_KEYS}", sorted(unknown))
            )
        objs = {k: admittance(admittance_spec.get(k, "unity")) for k in ADMITTANCE_KEYS}
    else:
        one = admittance(admittance_spec, **options)
        objs = dict.fromkeys(ADMITTANCE_KEYS, one)
    chi = np.empty((f.size, modal.n_pts, 3, 2), dtype=complex)
    for r, force in enumerate("DLM"):
        for c, comp in enumerate("uw"):
            chi[:, :, r, c] = objs[force + comp](f[:, None], u[None, :], section.B)
    cb = buffeting_coefficient_matrix(section)
    coef = 0.5 * section.rho * u[:, None, None] * cb
    g = np.einsum("i,irn,irc,firc->cfni", modal.tributary_lengths, modal.shapes, coef, chi)
    return g[0], g[1]


def modal_mean_forces(section: SectionAero, modal, U) -> np.ndarray:
    """Modal mean wind force Σ_i ℓ_i φ_n(x_i) · F̄(x_i) (Eq. 5.2), shape (n_modes,).

    Parameters
    ----------
    U : float or array_like
        [m/s] mean wind speed, scalar or shape (n_pts,).
    """
    u = _point_speeds(U, modal.n_pts)
    fbar = mean_forces(section, u)  # (n_pts, 3)
    return np.einsum("i,irn,ir->n", modal.tributary_lengths, modal.shapes, fbar)
