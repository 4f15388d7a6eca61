"""Covariance at lags from one-sided cross-spectra (Wiener–Khinchin, thesis Eq. 4.7).

    R_ik(τ) = ∫_0^{f_max} S_ik(f) cos(2π f τ) df.

Upper limit (ERRATA 15)
-----------------------
A process sampled at Δt only has frequencies in [0, f_N], f_N = 1/(2Δt). Two conventions are
offered, selected by ``f_max``:

``"nyquist"`` (default)
    Integrate to f_N. The covariance sequence R(jΔt) is then exactly that of a discrete process
    whose one-sided spectrum on [0, f_N] is S(f) itself, so an AR model fitted to it targets
    S(f) (the band-limited target).
``"folded"``
    Integrate far beyond f_N, to (2K + 1) f_N with K = :data:`FOLDED_ALIASES`: R(jΔt) is then
    (up to the truncated tail) the covariance of the *sampled continuous* process, whose
    spectrum is S folded into [0, f_N] (:func:`folded_spectrum`, the same K aliases). This is the
    convention of the thesis's MATLAB code (it integrates 0.01–10 Hz at Δt = 0.1 s).
a number [Hz]
    Integrate to that frequency, as given.

Any comparison of a simulated or AR spectrum must use the target matching the convention
(:func:`target_spectrum`).

Quadrature
----------
Composite Gauss–Legendre (:func:`scipy.special.roots_legendre`) on panels that are graded
geometrically towards f = 0 (ratio 2, down to 2⁻³⁰ of the first uniform panel) and uniform
above. Why: the cross-spectra of far points carry the coherence exp(−f c) with c up to ~230 s
(1186 m of deck at 42 m/s), so their mass sits at f ≲ 0.01 Hz, and the spectra peak near
U10/1200 ≈ 0.02 Hz, while the cosine needs resolution up to f_max. The uniform panels are at most
one period 1/τ_max of the fastest cosine wide; an m-point Gauss rule integrates cos over one
period with an error of order π^(2m)/(2m)! (≈ 1e-12 for m = 12, 16 by default). The whole rule is
a fixed set of nodes, so every pair and lag is done by one matrix product per block of nodes.

The error estimate (``return_error=True``) is |Q_m − Q_{m/2}| on the same panels, an upper
estimate of the error of Q_{m/2} and therefore conservative for Q_m; for ``"folded"`` it also
adds the tail beyond the upper limit, estimated as 1.5 F |S(F)| (an f^(−5/3) tail).

References
----------
Thesis Eq. (4.7) and Section 4.2.6.2. P. J. Davis and P. Rabinowitz, *Methods of Numerical
Integration*, 2nd ed., Academic Press, 1984, Sections 2.7 and 4.3 (composite Gauss rules).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import special

from .._checks import finite_array, nyquist_frequencies, positive, positive_int
from ..errors import ConfigurationError, expected_given

__all__ = [
    "FOLDED_ALIASES",
    "covariance_from_spectrum",
    "folded_spectrum",
    "frequency_rule",
    "resolve_upper_limit",
    "target_spectrum",
]

#: Number of aliases K on each side of the "folded" convention: integrate to (2K + 1) f_N.
FOLDED_ALIASES = 50

_GEOMETRIC_PANELS = 30


def resolve_upper_limit(f_max: str | float, dt: float) -> tuple[float, str]:
    """Upper integration limit [Hz] and convention name for ``f_max`` at time step ``dt`` [s].

    Returns
    -------
    (float, str)
        The limit F [Hz] and one of ``"nyquist"``, ``"folded"``, ``"explicit"``.
    """
    dt = positive("dt [s] time step", dt)
    f_n = 0.5 / dt
    if isinstance(f_max, str):
        if f_max == "nyquist":
            return f_n, "nyquist"
        if f_max == "folded":
            return (2 * FOLDED_ALIASES + 1) * f_n, "folded"
        raise ConfigurationError(expected_given("f_max", "'nyquist', 'folded' or [Hz] > 0", f_max))
    return positive("f_max [Hz] upper integration limit", f_max), "explicit"


def frequency_rule(
    f_max: float, tau_max: float, *, nodes_per_panel: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the composite Gauss–Legendre rule on [0, f_max].

    Parameters
    ----------
    f_max : float
        [Hz] upper limit, > 0.
    tau_max : float
        [s] largest lag the rule must resolve (the uniform panels are at most 1/τ_max wide).
    nodes_per_panel : int, optional
        Gauss points per panel.

    Returns
    -------
    nodes, weights : numpy.ndarray
        [Hz] and [Hz], shape (n_nodes,), with Σ weights = f_max.
    """
    f_max = positive("f_max [Hz]", f_max)
    m = positive_int("nodes_per_panel", nodes_per_panel)
    h = f_max if tau_max <= 0 else min(f_max, 1.0 / tau_max)
    n_uniform = int(np.ceil(f_max / h - 1e-9))
    h = f_max / n_uniform
    uniform = np.linspace(h, f_max, n_uniform)
    geometric = h * 2.0 ** -np.arange(_GEOMETRIC_PANELS, 0, -1)
    edges = np.concatenate([[0.0], geometric, uniform])
    x, w = special.roots_legendre(m)
    a, b = edges[:-1, None], edges[1:, None]
    nodes = (0.5 * (b - a) * x + 0.5 * (a + b)).ravel()
    weights = (0.5 * (b - a) * w).ravel()
    return nodes, weights


def covariance_from_spectrum(
    cross_spectrum: Callable[[np.ndarray], np.ndarray],
    lags,
    f_max: float,
    *,
    nodes_per_panel: int = 16,
    block: int = 256,
    return_error: bool = False,
    tail: bool = False,
):
    """Covariances R(τ) = ∫_0^{f_max} S(f) cos(2π f τ) df for many lags and pairs at once (4.7).

    Parameters
    ----------
    cross_spectrum : callable
        ``S(f)`` with ``f`` [Hz] of shape (n_f,) returning (n_f, ...) [m²/s²/Hz], one-sided
        (e.g. (n_f, n_pts, n_pts) cross-spectral matrices).
    lags : array_like
        [s] lags τ, shape (n_lag,), >= 0.
    f_max : float
        [Hz] upper limit (see :func:`resolve_upper_limit` for the conventions).
    nodes_per_panel : int, optional
        Gauss points per panel (default 16).
    block : int, optional
        Number of frequency nodes evaluated at once (bounds memory at block × prod(...)).
    return_error : bool, optional
        Also return the error estimate described in the module docstring.
    tail : bool, optional
        Add the estimated tail beyond ``f_max`` to the error estimate (for the "folded"
        convention, whose intended integral runs to ∞).

    Returns
    -------
    R : numpy.ndarray
        [m²/s²] shape (n_lag, ...).
    error : numpy.ndarray
        [m²/s²] shape (n_lag, ...), only with ``return_error``.
    """
    lags = finite_array("lags [s]", lags, ndim=1)
    if np.any(lags < 0):
        raise ConfigurationError(expected_given("lags [s]", "values >= 0", lags))
    tau_max = float(lags.max()) if lags.size else 0.0
    rules = [frequency_rule(f_max, tau_max, nodes_per_panel=nodes_per_panel)]
    if return_error:
        rules.append(frequency_rule(f_max, tau_max, nodes_per_panel=max(2, nodes_per_panel // 2)))
    results = []
    for nodes, weights in rules:
        total = None
        for start in range(0, nodes.size, block):
            f = nodes[start : start + block]
            S = np.asarray(cross_spectrum(f), dtype=float)
            trailing = S.shape[1:]
            kernel = weights[start : start + block] * np.cos(2 * np.pi * np.outer(lags, f))
            part = kernel @ S.reshape(f.size, -1)
            total = part if total is None else total + part
        results.append(total.reshape((lags.size, *trailing)))
    if not return_error:
        return results[0]
    error = np.abs(results[0] - results[1])
    if tail:
        S_top = np.abs(np.asarray(cross_spectrum(np.array([f_max])), dtype=float)[0])
        error = error + 1.5 * f_max * S_top
    return results[0], error


def folded_spectrum(
    spectrum: Callable[[np.ndarray], np.ndarray], f, dt: float, *, n_aliases: int = FOLDED_ALIASES
) -> np.ndarray:
    """Spectrum of the sampled process: S folded into [0, f_N] with K aliases on each side.

    S_fold(f) = Σ_{k=0}^{K} S(2k f_N + f) + Σ_{k=1}^{K} S(2k f_N − f),  0 <= f <= f_N,

    which is the DTFT of the covariance sequence integrated to (2K + 1) f_N ("folded").

    Parameters
    ----------
    spectrum : callable
        ``S(f)`` returning (n_f, ...) [m²/s²/Hz].
    f : array_like
        [Hz] frequencies in [0, f_N], shape (n_f,).
    dt : float
        [s] time step.
    n_aliases : int, optional
        K.

    Returns
    -------
    numpy.ndarray
        [m²/s²/Hz] shape (n_f, ...).
    """
    f = nyquist_frequencies(f, dt)
    f_n = 0.5 / dt
    total = np.asarray(spectrum(f), dtype=float).copy()
    for k in range(1, n_aliases + 1):
        total += spectrum(2 * k * f_n + f)
        total += spectrum(2 * k * f_n - f)
    return total


def target_spectrum(
    spectrum: Callable[[np.ndarray], np.ndarray], f, dt: float, f_max: str | float = "nyquist"
) -> np.ndarray:
    """The spectrum a discrete process fitted with convention ``f_max`` should reproduce.

    ``"nyquist"``: S(f) on [0, f_N]. ``"folded"``: :func:`folded_spectrum`. An explicit limit F
    below f_N gives S(f) for f <= F and 0 above; above f_N it folds the band [f_N, F].

    Parameters
    ----------
    spectrum : callable
        ``S(f)`` returning (n_f, ...) [m²/s²/Hz].
    f : array_like
        [Hz] frequencies in [0, f_N], shape (n_f,).
    dt : float
        [s] time step.
    f_max : {"nyquist", "folded"} or float
        The covariance convention.

    Returns
    -------
    numpy.ndarray
        [m²/s²/Hz] shape (n_f, ...).
    """
    F, mode = resolve_upper_limit(f_max, dt)
    f = nyquist_frequencies(f, dt)
    f_n = 0.5 / dt
    if mode == "nyquist":
        return np.asarray(spectrum(f), dtype=float)
    if mode == "folded":
        return folded_spectrum(spectrum, f, dt)
    S = np.asarray(spectrum(f), dtype=float)
    mask = (f <= F).reshape((-1,) + (1,) * (S.ndim - 1))
    total = S * mask
    k = 1
    while (2 * k - 1) * f_n < F:
        for g in (2 * k * f_n - f, 2 * k * f_n + f):
            m = (g <= F).reshape(mask.shape)
            total = total + np.asarray(spectrum(g), dtype=float) * m
        k += 1
    return total
