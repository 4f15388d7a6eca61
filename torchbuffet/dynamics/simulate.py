"""Coupled streaming buffeting simulation: wind → loads → modal Newmark → statistics.

One :class:`BuffetingSimulation` couples, for one mean wind speed U,

* a :class:`~torchbuffet.wind.WindSimulator` (AR or SRM streams of u and w at the load points),
* the buffeting loads of a :class:`~torchbuffet.aero.SectionAero` (quasi-steady, Eq. 5.3/5.4 with
  ERRATA 3), projected to modal forces f_b = G_u u + G_w w with the tributary lengths, optionally
  passed through the rational Sears filter (:class:`~torchbuffet.aero.buffeting.SearsFilter`,
  the time-domain aerodynamic admittance),
* a self-excited force model: a :class:`~torchbuffet.aero.self_excited.LinearSelfExcited`
  (``none``, ``quasi_steady``, ``rational``) inside the monolithic Newmark step, or the
  :class:`~torchbuffet.aero.self_excited.QuasiSteadyNonlinear` load evaluated from the
  instantaneous relative wind at every step (predictor-corrector),
* the batched :class:`~torchbuffet.dynamics.newmark.Newmark` integrator of a
  :class:`~torchbuffet.structure.modal.ModalModel`,

and advances many realisations together, chunk by chunk. Nothing is stored beyond a chunk except
what is asked for: running statistics (mean, RMS, max |·|) of p, h, θ at every deck load point,
time histories at a few stations, and streaming Welch PSDs at the stations.

Conventions
-----------
* Response components are (p, h, θ) = (u_y [m], u_z [m], θ_x [rad]) at the load points, in that
  order on the last axis.
* For the linear models the simulated response is the *fluctuating* part; the mean (static) wind
  response is computed separately (:func:`static_response`) and reported beside it. The
  non-linear quasi-steady model simulates the total response, starting from the static one
  (with ``include_mean=False`` its loads are fluctuations and it starts at rest).
* The wind is sampled at the wind time step Δt_w; the structure may take ``substeps`` Newmark
  steps per wind step, with the modal forces interpolated linearly in between. Outputs are at the
  wind samples.
* The structure starts at rest (or at its static equilibrium) while the wind starts in its
  stationary state, so the first ``burn_in`` wind steps are simulated but not recorded. The
  default ``"auto"`` takes 3/σ_min, σ_min the slowest decay rate -Re(λ) of the coupled
  aeroelastic system, after which the start-up transient's share of the response variance is
  below e^(-6) ≈ 0.25 %.
* Realisation r depends only on (seed, r): batches of any size, run in any order or on several
  machines (``first_realisation``), give the same realisations.
* The engine runs on torch's intra-op thread pool as the caller configured it
  (``torch.set_num_threads``); it never changes the thread count.

Statistics
----------
Per realisation, the mean and the mean square of every deck DOF r = φ_rᵀ q follow from the time
sums of the modal coordinates, Σ_t q_t and Σ_t q_t q_tᵀ (float64), as φ_rᵀ (Σ q)/n and
φ_rᵀ (Σ q qᵀ) φ_r / n: 2 n_modes² flops per step instead of a pass over all 3 n_pts DOFs per
statistic. Only max |·| needs the DOFs themselves; they are formed in short time blocks (so
memory stays O(batch · n_pts) whatever the chunk length) and reduced with one min/max pass.

The Monte Carlo standard error of an ensemble RMS is derived from the per-realisation
statistics, which are independent across realisations (each record has its own noise and its
own burn-in), so no assumption about the correlation in time is needed
(:meth:`BuffetingResult.std_error`).

Frequency-domain references of the same simulation
--------------------------------------------------
:meth:`BuffetingSimulation.frequency_domain` gives what the time-domain statistics estimate:

* ``kind="discrete"``: the exact stationary response of the *discrete* scheme. One wind step of
  the coupled Newmark scheme (substeps and the linear force interpolation folded in) is the
  linear map x_{i+1} = A x_i + B0 f_i + B1 f_{i+1}, so the sampled response is
  q̂ = H_d f̂ with H_d(z) = C (zI - A)⁻¹ (B0 + z B1) at z = e^{i2πfΔt}; the sampled modal
  forces f_i = G_u u_i + G_w w_i have the one-sided spectrum S_f = Σ_c G_c S_AR,c G_cᵀ of the
  AR models on [0, f_N]. S_q = H_d S_f H_dᴴ is periodic in f, so the trapezoidal rule on a
  uniform grid converges geometrically: on M = 2 n_f points per period its error is the
  response autocovariance at lag M Δt (aliasing), ≈ r^M for the largest pole radius r of the
  scheme and the AR models.
* ``kind="continuous"``: the classical frequency-domain solution
  (:func:`~torchbuffet.analysis.frequency_domain.buffeting_response`) of the continuous
  equations with the same load spectrum on [0, f_N] (ERRATA 15). It differs from the discrete
  one by the time discretisation, in two parts: the trapezoidal rule maps ω to
  (2/Δt) tan(ωΔt/2) (periods elongate by ≈ (ωΔt)²/12, about 1 % at 0.55 Hz and Δt = 0.1 s;
  O(Δt²), reduced by ``substeps``), and the scheme integrates the sampled force interpolated
  linearly between wind samples, whose spectrum is sinc⁴(fΔt) S_f rather than S_f
  (≈ 1 - (πfΔt)²·2/3 at low f; not reduced by substeps, as it is a property of the wind
  samples). For the Qingzhou case both are below 1 % of the RMS
  (scripts/td_vs_fd_qingzhou.py).

Aerodynamic admittance
----------------------
The thesis takes χ = 1. With ``admittance="sears"`` (or a fitted
:class:`~torchbuffet.aero.buffeting.SearsFilter`) the buffeting forces pass through the rational
approximation H(k) of the leading-edge Sears function, k = ωB/(2U), advanced with the exact
update for piecewise-linear input. One mean speed acts along the deck, so the filter is the same
at every load point and commutes with the (linear) projection to modal forces: the linear models
filter the n_modes modal forces, not the 2 n_pts gusts (exact, and cheaper). The non-linear
quasi-steady model filters the gusts u, w at every point before its loads (an "equivalent gust":
the admittance of the linearised loads, a modelling choice for the non-linear ones). The
frequency-domain references apply |H_d(z)|² (discrete, the sampled recursion exactly) or |H|²
(continuous) to the load spectrum; the filter's own error against the exact Sears function is
:meth:`~torchbuffet.aero.buffeting.SearsFilter.error` (|χ|² within 9 % for 3 poles).

References
----------
Thesis Sections 5.2-5.3 and 6.4; ERRATA 3, 6, 10, 15.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .._checks import nonnegative, nyquist_frequencies, positive, positive_int
from ..aero.buffeting import (
    SearsFilter,
    modal_buffeting_matrices,
    modal_mean_forces,
    time_domain_admittance,
)
from ..aero.section import SectionAero
from ..aero.self_excited import LinearSelfExcited, QuasiSteadyNonlinear
from ..analysis.stats import StreamingWelch
from ..errors import (
    AeroelasticInstabilityError,
    ConfigurationError,
    ShapeError,
    UnknownNameError,
    expected_given,
)
from ..structure.modal import ModalModel
from .newmark import Newmark, NewmarkState

__all__ = [
    "COMPONENTS",
    "BuffetingResult",
    "BuffetingSimulation",
    "StaticResponse",
    "default_stations",
    "static_response",
]

#: Response components on the last axis of every response array.
COMPONENTS = ("p", "h", "theta")
_UNITS = {"p": "m", "h": "m", "theta": "rad"}
_LABELS = {"p": "lateral p", "h": "vertical h", "theta": "torsional θ"}


def default_stations(modal: ModalModel) -> dict[str, int]:
    """Mid-span and quarter-span stations of a deck: the load points nearest to them.

    The main span is taken as the longest span between the deck's supports when the model's
    metadata records them (``metadata["spans"]`` in [m]); otherwise the whole deck. For the
    Qingzhou preset these are points 44 and 33 of the thesis (0-based 43 and 32).
    """
    x = modal.x
    spans = modal.metadata.get("spans")
    if spans:
        edges = np.concatenate([[x[0]], x[0] + np.cumsum(spans)])
        k = int(np.argmax(spans))
        a, b = edges[k], edges[k + 1]
    else:
        a, b = x[0], x[-1]
    mid = int(np.argmin(np.abs(x - (a + b) / 2)))
    quarter = int(np.argmin(np.abs(x - (a + (b - a) / 4))))
    return {"mid-span": mid, "quarter-span": quarter}


# ====================================================================== static response
@dataclass(frozen=True, eq=False)
class StaticResponse:
    """Deck displacement under the mean wind forces (Figs. 6.25-6.26).

    Attributes
    ----------
    U : float
        [m/s] mean wind speed.
    q : numpy.ndarray
        Modal coordinates, (n_modes,).
    displacement : numpy.ndarray
        (p [m], h [m], θ [rad]) at the load points, (n_pts, 3).
    x : numpy.ndarray
        [m] load-point coordinates, (n_pts,).
    aeroelastic : bool
        Whether the aeroelastic stiffness Re Q_se(0) was included.
    """

    U: float
    q: np.ndarray
    displacement: np.ndarray
    x: np.ndarray
    aeroelastic: bool

    def summary(self) -> str:
        """Largest static displacement of each component."""
        d = self.displacement
        parts = [
            f"max|{c}| = {np.abs(d[:, i]).max():.4g} {_UNITS[c]}" for i, c in enumerate(COMPONENTS)
        ]
        return f"static wind response at U = {self.U:g} m/s: " + ", ".join(parts)

    def plot(self, component: str = "h", *, ax=None, **kw):
        """Plot one component along the deck; returns the axes."""
        import matplotlib.pyplot as plt

        i = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3))
        ax.plot(self.x, self.displacement[:, i], **kw)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(f"static {_LABELS[component]} [{_UNITS[component]}]")
        ax.set_title(f"Static wind response, U = {self.U:g} m/s")
        ax.grid(True, alpha=0.3)
        return ax


def static_response(
    modal: ModalModel,
    section: SectionAero,
    U: float,
    *,
    self_excited: LinearSelfExcited | None = None,
) -> StaticResponse:
    """Static deck response to the mean wind forces (5.2): solve (K - K_ae) q̄ = Φᵀ F̄.

    The modal stiffness is reduced by the aeroelastic stiffness Re Q_se(0) of the self-excited
    model when one is given (for the quasi-steady and rational models this is the moment slope
    C'_M and lift slope C'_L acting on the static twist). The solution is modal: with a truncated
    basis it misses the static flexibility of the discarded modes, which is small for the deck's
    lateral and vertical response to a distributed load but should be checked with the full FE
    model for design.

    Parameters
    ----------
    modal : ModalModel
    section : SectionAero
    U : float
        [m/s] mean wind speed at deck height.
    self_excited : LinearSelfExcited, optional
        Model whose zero-frequency stiffness is included (default: none).
    """
    U = positive("U [m/s] mean wind speed", U)
    f = modal_mean_forces(section, modal, U)
    k = modal.stiffness_matrix.astype(float)
    aeroelastic = self_excited is not None
    if aeroelastic:
        k = k - np.real(self_excited.transfer(0.0)[0])
    q = np.linalg.solve(k, f)
    disp = np.einsum("icn,n->ic", modal.shapes, q)
    return StaticResponse(U=U, q=q, displacement=disp, x=modal.x.copy(), aeroelastic=aeroelastic)


# ====================================================================== result
@dataclass(frozen=True, eq=False)
class BuffetingResult:
    """Response statistics of a Monte Carlo buffeting simulation at one mean speed.

    All per-realisation arrays are (n_realisations, n_pts, 3) with components (p, h, θ).

    Attributes
    ----------
    U : float
        [m/s] mean wind speed.
    model : str
        Self-excited force model.
    dt : float
        [s] wind (output) time step.
    n_t : int
        Recorded steps per realisation (after the burn-in).
    burn_in : int
        Wind steps simulated before recording.
    substeps : int
        Newmark steps per wind step.
    x : numpy.ndarray
        [m] load-point coordinates, (n_pts,).
    mean, mean_square, max_abs : numpy.ndarray
        Per-realisation time mean, mean square and max |·| of the simulated response (the
        fluctuating part for linear models, the total for the non-linear model).
    static : StaticResponse
        Mean wind response.
    total : bool
        True if the simulated response includes the mean (non-linear model with its mean
        forces).
    stations : dict
        Station name -> load-point index.
    histories : numpy.ndarray or None
        Station time histories of the first ``n_histories`` realisations,
        (n_t, n_histories, n_stations, 3).
    psd_f, psd : numpy.ndarray or None
        [Hz] frequencies (n_f,) and the ensemble-averaged one-sided Welch PSDs of the stations,
        (n_f, n_stations, 3) [unit²/Hz].
    acc_mean_square : numpy.ndarray or None
        Per-realisation mean square of the accelerations [m²/s⁴, rad²/s⁴], when recorded.
    seed, first_realisation : int
        Noise keys: realisation r of this result is global realisation first_realisation + r.
    wall_seconds : float
        Wall time of the run.
    info : dict
        Settings and diagnostics (AR orders, burn-in rule, stability margin, ...).
    acc_max_abs : numpy.ndarray or None
        Per-realisation max |acceleration| [m/s², rad/s²], when recorded.
    """

    U: float
    model: str
    dt: float
    n_t: int
    burn_in: int
    substeps: int
    x: np.ndarray
    mean: np.ndarray
    mean_square: np.ndarray
    max_abs: np.ndarray
    static: StaticResponse
    total: bool
    stations: dict[str, int]
    histories: np.ndarray | None
    psd_f: np.ndarray | None
    psd: np.ndarray | None
    acc_mean_square: np.ndarray | None
    seed: int
    first_realisation: int
    wall_seconds: float
    info: dict[str, Any] = field(default_factory=dict)
    acc_max_abs: np.ndarray | None = None

    @property
    def n_realisations(self) -> int:
        """Number of realisations."""
        return int(self.mean.shape[0])

    # ------------------------------------------------------------------ ensemble statistics
    def std(self) -> np.ndarray:
        """Ensemble RMS of the fluctuating response about the ensemble mean, (n_pts, 3).

        σ² = mean_r(ms_r) - μ², μ the ensemble mean; for linear models μ → 0.
        """
        mu = self.mean.mean(0)
        return np.sqrt(np.maximum(self.mean_square.mean(0) - mu**2, 0.0))

    def std_error(self) -> np.ndarray:
        """Monte Carlo standard error of :meth:`std`, (n_pts, 3).

        σ̂² = mean_r(ms_r) - μ̂², μ̂ = mean_r(m_r), is a smooth function of the two ensemble means
        of the per-realisation time mean m_r and mean square ms_r. The records are independent
        (own noise, own burn-in), so by the delta method σ̂² has the standard error
        sd_r(ms_r - 2 μ̂ m_r)/√R (for μ̂ = 0, the linear models, this is sd_r(ms_r)/√R), and
        SE(σ̂) = SE(σ̂²)/(2σ̂). Within one record the samples are correlated in time; that is
        already inside the scatter of ms_r across records, so no correlation time is needed.
        The estimate itself has about √(2/(R-1)) relative uncertainty (χ² with R - 1 dof).
        """
        r = self.n_realisations
        if r < 2:
            return np.full(self.mean.shape[1:], np.nan)
        mu = self.mean.mean(0)
        influence = self.mean_square - 2.0 * mu * self.mean
        se_var = influence.std(0, ddof=1) / math.sqrt(r)
        s = self.std()
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s > 0, se_var / (2 * s), np.nan)

    def envelope(self) -> dict[str, np.ndarray]:
        """Envelope of maxima along the span (Figs. 6.23-6.24), each (n_pts, 3).

        ``mean_peak``: the ensemble mean of each realisation's max |·| (the expected extreme over
        one record); ``max``: the largest over all realisations. For linear models these are
        peaks of the fluctuating part; add ``static`` for the total.
        """
        return {"mean_peak": self.max_abs.mean(0), "max": self.max_abs.max(0)}

    def at(self, station: str | int) -> dict[str, Any]:
        """RMS (with its standard error), static value and mean peak at one station."""
        i = self.stations[station] if isinstance(station, str) else int(station)
        s, se = self.std()[i], self.std_error()[i]
        env = self.envelope()["mean_peak"][i]
        return {
            c: {
                "rms": float(s[k]),
                "rms_standard_error": float(se[k]),
                "static": float(self.static.displacement[i, k]),
                "mean_peak": float(env[k]),
                "unit": _UNITS[c],
            }
            for k, c in enumerate(COMPONENTS)
        }

    def summary(self) -> str:
        """RMS at the stations with Monte Carlo standard errors."""
        lines = [
            f"BuffetingResult: U = {self.U:g} m/s, model {self.model!r}, "
            f"{self.n_realisations} realisations x {self.n_t} steps (dt = {self.dt:g} s, "
            f"burn-in {self.burn_in} steps, {self.substeps} substep(s)), "
            f"{self.wall_seconds:.1f} s",
        ]
        for name, i in self.stations.items():
            st = self.at(i)
            parts = [
                f"{c} {v['rms']:.4g} ± {v['rms_standard_error']:.2g} {v['unit']}"
                for c, v in st.items()
            ]
            lines.append(f"  {name} (x = {self.x[i]:.1f} m) RMS: " + ", ".join(parts))
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable digest: settings, station statistics and RMS along the deck."""
        s, se = self.std(), self.std_error()
        return {
            "U": self.U,
            "model": self.model,
            "dt": self.dt,
            "n_t": self.n_t,
            "burn_in": self.burn_in,
            "substeps": self.substeps,
            "n_realisations": self.n_realisations,
            "seed": self.seed,
            "first_realisation": self.first_realisation,
            "wall_seconds": self.wall_seconds,
            "stations": {
                name: {"index": i, "x": float(self.x[i]), **self.at(i)}
                for name, i in self.stations.items()
            },
            "along_deck": {
                "x": self.x.tolist(),
                **{f"rms_{c}": s[:, k].tolist() for k, c in enumerate(COMPONENTS)},
                **{f"rms_se_{c}": se[:, k].tolist() for k, c in enumerate(COMPONENTS)},
                **{
                    f"static_{c}": self.static.displacement[:, k].tolist()
                    for k, c in enumerate(COMPONENTS)
                },
            },
            "info": self.info,
        }

    def save(self, directory: str | Path) -> Path:
        """Write ``results.json`` (digest) and ``results.npz`` (all arrays); returns the folder."""
        import json

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        (d / "results.json").write_text(json.dumps(self.to_dict(), indent=2, default=float))
        arrays = {
            "x": self.x,
            "mean": self.mean,
            "mean_square": self.mean_square,
            "max_abs": self.max_abs,
            "static": self.static.displacement,
        }
        for name in ("histories", "psd_f", "psd", "acc_mean_square", "acc_max_abs"):
            v = getattr(self, name)
            if v is not None:
                arrays[name] = v
        np.savez(d / "results.npz", **arrays)
        return d

    # ------------------------------------------------------------------ plots
    def _station(self, station: str | int) -> tuple[str, int, int]:
        if isinstance(station, str):
            i = self.stations[station]
            name = station
        else:
            i = int(station)
            name = next((k for k, v in self.stations.items() if v == i), f"point {i + 1}")
        return name, i, list(self.stations.values()).index(i)

    def plot_history(self, station: str | int, component: str, *, realisation: int = 0, ax=None):
        """Time history of one component at a station (Figs. 6.15-6.20, 6.28-6.33)."""
        import matplotlib.pyplot as plt

        if self.histories is None:
            raise ConfigurationError("no time histories were recorded (n_histories = 0)")
        name, i, s = self._station(station)
        k = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 2.6))
        t = (self.burn_in + np.arange(self.n_t)) * self.dt
        y = self.histories[:, realisation, s, k]
        if not self.total:
            y = y + self.static.displacement[i, k]
        ax.plot(t, y, lw=0.7)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{_LABELS[component]} [{_UNITS[component]}]")
        ax.set_title(f"{name}, U = {self.U:g} m/s, {self.model}")
        ax.grid(True, alpha=0.3)
        return ax

    def plot_psd(
        self,
        station: str | int,
        component: str,
        *,
        ax=None,
        reference=None,
        mark: Sequence[float] | None = None,
        label: str = "time domain (Welch)",
    ):
        """Response PSD at a station (Figs. 6.21-6.22).

        Parameters
        ----------
        reference : tuple (f [Hz], S[, label]) or a list of them, optional
            Frequency-domain solutions to draw on top.
        mark : sequence of float, optional
            [Hz] frequencies to mark (e.g. the modal frequencies).

        The vertical axis spans ten decades below the peak: the scheme's spectrum falls
        steeply at the Nyquist frequency, which would otherwise compress the plot.
        """
        import matplotlib.pyplot as plt

        if self.psd is None:
            raise ConfigurationError("no PSDs were recorded (psd_segment = 0)")
        name, _, s = self._station(station)
        k = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.5))
        td = self.psd[1:, s, k]
        ax.loglog(self.psd_f[1:], td, lw=0.9, label=label)
        refs = [] if reference is None else reference
        if isinstance(refs, tuple):
            refs = [refs]
        for j, ref in enumerate(refs):
            f_r, s_r = ref[0], ref[1]
            lab = ref[2] if len(ref) > 2 else "frequency domain"
            ax.loglog(f_r, s_r, ("k--", "C3:", "C2-.")[j % 3], lw=0.9, label=lab)
        top = float(np.max(td)) if td.size else 0.0
        if top > 0:
            ax.set_ylim(bottom=top * 1e-10)
        for fm in mark or ():
            ax.axvline(fm, color="0.7", lw=0.6, zorder=0)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"S [{_UNITS[component]}²/Hz]")
        ax.set_title(f"{_LABELS[component]} at {name}, U = {self.U:g} m/s")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        return ax

    def plot_envelope(self, component: str, *, ax=None, include_static: bool = True):
        """Maxima of one component along the span (Figs. 6.23-6.24).

        For the linear models the peaks are those of the fluctuating part, so with
        ``include_static`` the envelope of the total displacement is drawn as static ± peak
        (the band between the expected extremes of one record); the non-linear model's peaks are
        of the total |·| already.
        """
        import matplotlib.pyplot as plt

        k = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3))
        env = self.envelope()
        peak, top = env["mean_peak"][:, k], env["max"][:, k]
        if include_static and not self.total:
            base = self.static.displacement[:, k]
            ax.fill_between(
                self.x, base - peak, base + peak, alpha=0.3, label="static ± mean of peaks"
            )
            ax.plot(self.x, base + top, "C1--", lw=0.9, label="static ± largest peak")
            ax.plot(self.x, base - top, "C1--", lw=0.9)
            ax.plot(self.x, base, "k-", lw=0.9, label="static")
        else:
            what = "|total|" if self.total else "|fluctuation|"
            ax.plot(self.x, peak, label=f"mean of peaks of {what}")
            ax.plot(self.x, top, "--", label=f"largest peak of {what}")
        ax.plot(self.x, self.std()[:, k], ":", label="RMS (fluctuation)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(f"{_LABELS[component]} [{_UNITS[component]}]")
        ax.set_title(f"Maximum {_LABELS[component]} along the span, U = {self.U:g} m/s")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        return ax


# ====================================================================== simulation
class BuffetingSimulation:
    """The coupled wind-bridge system at one mean wind speed, ready to run.

    Parameters
    ----------
    modal : ModalModel
        Modes at the deck load points (the wind points).
    section : SectionAero
        Deck section aerodynamics.
    wind : WindSimulator
        Generators of u and w at ``modal``'s load points (same order), with time step Δt_w.
    U : float
        [m/s] mean wind speed at deck height. Must equal the wind field's mean speed at the load
        points (the linear operators assume one speed along the deck).
    self_excited : LinearSelfExcited, QuasiSteadyNonlinear or None
        Self-excited force model built for this U (``None``: buffeting forces only).
    substeps : int, optional
        Newmark steps per wind step (default 1); forces are interpolated linearly in between.
    burn_in : int, float or "auto", optional
        Wind steps simulated before recording: an int is a number of steps, a float is seconds,
        "auto" is 3/σ_min (module docstring).
    stations : mapping name -> index, optional
        Stations for histories and PSDs (default :func:`default_stations`).
    beta, gamma : float, optional
        Newmark parameters (default average acceleration).
    scheme : {"monolithic", "fixed_point"}, optional
        Solution of the self-excited coupling per step (see :class:`Newmark`).
    rtol, max_iter : optional
        Iteration tolerance and limit of the fixed-point scheme and the non-linear load.
    displacement_bound : float, optional
        [m] a deck displacement amplitude treated as divergence (default 1000 m).
    dtype : torch.dtype, optional
        torch.float64 (default) or torch.float32.
    admittance : "unity", "sears", SearsFilter or None, optional
        Aerodynamic admittance of the buffeting forces (module docstring): ``None``/"unity"
        (default, the thesis's χ = 1), "sears" (the 3-pole :class:`SearsFilter`) or a fitted
        filter. |χ|²-only models (Liepmann, Davenport) have no causal realisation here.
    critical_speed : float or callable, optional
        [m/s] the critical (flutter or divergence) speed, when known, quoted by the stability
        pre-check and by :class:`~torchbuffet.errors.AeroelasticInstabilityError`; or a factory
        ``U [m/s] -> LinearSelfExcited`` of the model at other speeds, from which the pre-check
        computes it (:func:`~torchbuffet.analysis.flutter.state_space_flutter` over
        (0, U], only when the system is unstable at U).

    Attributes
    ----------
    static : StaticResponse
        Mean wind response.
    burn_in : int
        Wind steps simulated before recording.
    max_growth_rate : float
        [1/s] largest Re λ of the coupled (linearised) continuous system; ≥ 0 is unstable.
    slowest_decay_rate : float or None
        [1/s] smallest -Re λ when stable (sets the ``"auto"`` burn-in).
    critical_speed : float or None
        [m/s] as given, or computed from a factory when the system is unstable at U.
    integrator : Newmark
        The batched integrator (at Δt_w / substeps).

    Examples
    --------
    >>> modal = qingzhou_modal_model(rayleigh="thesis")
    >>> section = SectionAero.qingzhou()
    >>> field = WindField.qingzhou(42.0).with_points(modal.coordinates)
    >>> wind = WindSimulator.from_field(field, 0.1)  # fidelity-selected AR orders
    >>> rfa = fit_rational(qingzhou_flutter_derivatives(0.0))
    >>> op = build_self_excited("rational", modal, section, 42.0, rfa=rfa)
    >>> sim = BuffetingSimulation(modal, section, wind, 42.0, self_excited=op)
    >>> res = sim.run(256, 4096, batch=128, seed=0)
    >>> res.at("mid-span")["h"]  # RMS with its Monte Carlo standard error, static, mean peak
    >>> sim.frequency_domain("discrete").rms(points=[43])  # what res.std() estimates
    """

    def __init__(
        self,
        modal: ModalModel,
        section: SectionAero,
        wind,
        U: float,
        *,
        self_excited: LinearSelfExcited | QuasiSteadyNonlinear | None = None,
        substeps: int = 1,
        burn_in: int | float | str = "auto",
        stations: dict[str, int] | None = None,
        beta: float = 0.25,
        gamma: float = 0.5,
        scheme: str = "monolithic",
        rtol: float | None = None,
        max_iter: int = 50,
        displacement_bound: float = 1000.0,
        dtype: torch.dtype = torch.float64,
        critical_speed: float | Callable[[float], LinearSelfExcited] | None = None,
        admittance: str | SearsFilter | None = None,
    ):
        if not isinstance(modal, ModalModel):
            raise ConfigurationError(expected_given("modal", "a ModalModel", modal))
        if not isinstance(section, SectionAero):
            raise ConfigurationError(expected_given("section", "a SectionAero", section))
        self.U = positive("U [m/s] mean wind speed", U)
        comps = tuple(getattr(wind, "components", ()))
        if comps != ("u", "w"):
            raise ConfigurationError(
                expected_given("wind.components", "('u', 'w') (a WindSimulator)", comps)
            )
        n_pts = modal.n_pts
        mean_speed = np.asarray(wind.mean_speed, dtype=float)
        if mean_speed.shape != (n_pts,):
            raise ShapeError(
                expected_given(
                    "wind.mean_speed", f"one speed per load point ({n_pts},)", mean_speed
                )
            )
        if not np.allclose(mean_speed, self.U, rtol=1e-6, atol=0.0):
            raise ConfigurationError(
                expected_given(
                    "wind.mean_speed [m/s]",
                    f"the deck speed U = {self.U:g} m/s at every load point",
                    f"{mean_speed.min():.4g}..{mean_speed.max():.4g} m/s",
                )
            )
        self.modal, self.section, self.wind = modal, section, wind
        self.admittance = time_domain_admittance(admittance)
        self.dt_wind = positive("wind.dt [s]", wind.dt)
        self.substeps = positive_int("substeps", substeps)
        self.dt = self.dt_wind / self.substeps
        if dtype not in (torch.float32, torch.float64):
            raise ConfigurationError(
                expected_given("dtype", "torch.float32 or torch.float64", dtype)
            )
        self.dtype = dtype
        self.stations = dict(default_stations(modal) if stations is None else stations)
        for name, i in self.stations.items():
            if not 0 <= int(i) < n_pts:
                raise ConfigurationError(
                    expected_given(f"station {name!r} index", f"0..{n_pts - 1}", i)
                )

        linear = None if isinstance(self_excited, QuasiSteadyNonlinear) else self_excited
        if self_excited is not None and not isinstance(
            self_excited, LinearSelfExcited | QuasiSteadyNonlinear
        ):
            raise ConfigurationError(
                expected_given(
                    "self_excited", "LinearSelfExcited, QuasiSteadyNonlinear or None", self_excited
                )
            )
        self.self_excited = self_excited
        self.nonlinear = isinstance(self_excited, QuasiSteadyNonlinear)
        # The non-linear model simulates the total response when its loads include the mean
        # forces (starting from the static state), else the fluctuation (starting at rest).
        self.total = self.nonlinear and bool(self_excited.include_mean)
        self.model = (
            "quasi_steady_nonlinear"
            if self.nonlinear
            else ("none" if linear is None else (linear.model or "linear"))
        )

        # Modal influence of the turbulence (unit admittance, tributary lengths included).
        g_u, g_w = modal_buffeting_matrices(section, modal, self.U)
        # Shapes as one (n_modes, 3 n_pts) matrix: response[..., i, c] = q @ phi[:, 3 i + c].
        phi = np.transpose(modal.shapes, (2, 0, 1)).reshape(modal.n_modes, 3 * n_pts)
        self._phi = torch.as_tensor(phi.copy(), dtype=dtype)
        self._phi64 = torch.as_tensor(phi.copy(), dtype=torch.float64)
        st = modal.shapes[list(self.stations.values())].transpose(2, 0, 1)  # (n_modes, n_st, 3)
        self._phi_st = torch.as_tensor(st.reshape(modal.n_modes, -1).copy(), dtype=dtype)

        self.static = static_response(modal, section, self.U, self_excited=linear)
        if self.nonlinear:
            self.static = static_response(
                modal, section, self.U, self_excited=self_excited.linearise(modal)
            )

        # Stability of the coupled linear(ised) system, and the slowest decay for the burn-in.
        self._linear_operator = self_excited.linearise(modal) if self.nonlinear else linear
        eig = np.linalg.eigvals(self._state_matrix(self._linear_operator))
        self.max_growth_rate = float(eig.real.max())
        factory = None
        if callable(critical_speed) and not isinstance(critical_speed, int | float):
            factory, critical_speed = critical_speed, None
        elif critical_speed is not None:
            critical_speed = positive("critical_speed [m/s]", critical_speed)
        if self.max_growth_rate >= 0:
            if factory is not None:
                critical_speed = self._critical_speed_from(factory)
            where = (
                f" (critical speed {critical_speed:.4g} m/s)" if critical_speed is not None else ""
            )
            warnings.warn(
                f"the coupled aeroelastic system is unstable at U = {self.U:g} m/s{where}: largest "
                f"growth rate Re(λ) = {self.max_growth_rate:.3g} 1/s. The run will stop with "
                "AeroelasticInstabilityError when the response diverges.",
                RuntimeWarning,
                stacklevel=2,
            )
            decay = None
        else:
            # Oscillatory and real (lag-state) eigenvalues alike: the slowest one governs, and
            # the admittance filter's states start from a steady state, not a stationary one.
            decay = float((-eig.real).min())
            if self.admittance is not None:
                decay = min(decay, float(self.admittance.rates(self.U, section.B).min()))
        self.slowest_decay_rate = decay
        self.burn_in = self._burn_in_steps(burn_in, decay)
        self.critical_speed = critical_speed

        max_phi = float(np.abs(modal.shapes[:, :2]).max())
        q_bound = positive("displacement_bound [m]", displacement_bound) / max(max_phi, 1e-300)
        load = self._nonlinear_load if self.nonlinear else None
        self.integrator = Newmark(
            modal.mass_matrix,
            modal.damping_matrix,
            modal.stiffness_matrix,
            self.dt,
            self_excited=linear,
            beta=beta,
            gamma=gamma,
            scheme=scheme,
            load=load,
            rtol=rtol,
            max_iter=max_iter,
            bound=q_bound,
            dtype=dtype,
        )
        g_u_t, g_w_t = (torch.as_tensor(g.T.copy(), dtype=dtype) for g in (g_u, g_w))
        self._g_u, self._g_w = g_u_t, g_w_t  # (n_pts, n_modes): forces = u @ G_uᵀ + w @ G_wᵀ
        self._g_u_np, self._g_w_np = g_u, g_w
        self._load_cache: dict[int, np.ndarray] = {}
        self._wind_chunk: torch.Tensor | None = None  # current (n_sub, b, 2 n_pts) for the load

    # ------------------------------------------------------------------ helpers
    def _state_matrix(self, op: LinearSelfExcited | None) -> np.ndarray:
        """First-order state matrix of the structure with the linear operator ``op``."""
        m = self.modal
        if op is None:
            n = m.n_modes
            op = LinearSelfExcited(U=self.U, stiffness=np.zeros((n, n)), damping=np.zeros((n, n)))
        return op.state_matrix(m.mass_matrix, m.damping_matrix, m.stiffness_matrix)

    def _critical_speed_from(self, factory: Callable[[float], Any]) -> float | None:
        """Lowest critical speed in (0, U] of the model built by ``factory`` (state-space sweep).

        The operator at U is unstable here, so g(U) = max Re λ >= 0 and a crossing exists below U
        unless the system is unstable at all speeds of the grid (then None).
        """
        from ..analysis.flutter import state_space_flutter

        def build(u: float):
            op = factory(float(u))
            return op.linearise(self.modal) if isinstance(op, QuasiSteadyNonlinear) else op

        speeds = np.linspace(self.U / 40, self.U, 40)
        result = state_space_flutter(self.modal, build, speeds)
        return result.critical_speed

    def _burn_in_steps(self, burn_in, decay: float | None) -> int:
        if isinstance(burn_in, str):
            if burn_in != "auto":
                raise ConfigurationError(
                    expected_given("burn_in", "'auto', a number of steps or seconds", burn_in)
                )
            if decay is None or decay <= 0:
                return 0
            return math.ceil(3.0 / decay / self.dt_wind)
        if isinstance(burn_in, bool):
            raise ConfigurationError(expected_given("burn_in", "a number", burn_in))
        if isinstance(burn_in, int):
            return int(nonnegative("burn_in [steps]", burn_in))
        return math.ceil(nonnegative("burn_in [s]", burn_in) / self.dt_wind)

    def _nonlinear_load(self, j: int, q: torch.Tensor, q_dot: torch.Tensor) -> torch.Tensor:
        """Modal force of the non-linear quasi-steady model at structural step j."""
        wind = self._wind_chunk
        k = j - self._chunk_first_step
        uw = wind[k]
        n = self.modal.n_pts
        return self.self_excited.modal_forces(self.modal, q, q_dot, uw[:, :n], uw[:, n:])

    def _fine(self, coarse: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """Linear interpolation of wind-step samples to the Newmark steps.

        ``coarse`` (n, b, m) are samples at wind steps i+1..i+n, ``last`` (b, m) at step i; the
        result (n·s, b, m) holds the values at the structural steps s·i+1 .. s·(i+n).
        """
        s = self.substeps
        if s == 1:
            return coarse
        prev = torch.cat([last.unsqueeze(0), coarse[:-1]], 0)
        frac = torch.arange(1, s + 1, dtype=coarse.dtype) / s  # (s,)
        fine = prev.unsqueeze(1) + frac[None, :, None, None] * (coarse - prev).unsqueeze(1)
        return fine.reshape(-1, *coarse.shape[1:])

    # ------------------------------------------------------------------ discrete map and FD
    def discrete_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One wind step of the (linearised) scheme: x_{i+1} = A x_i + B0 f_i + B1 f_{i+1}.

        x = (q, q̇, y_1..y_n_lag) (see :meth:`Newmark.discrete_map`) at the wind samples, f the
        modal buffeting force at the wind samples. With ``substeps`` s > 1 the s Newmark steps
        of one wind step, with the force interpolated linearly in between
        (g_k = (1 - k/s) f_i + (k/s) f_{i+1}), compose to the same form::

            A = A_1^s,   B0 = Σ_k A_1^{s-1-k} [(1 - k/s) B0_1 + (1 - (k+1)/s) B1_1],
            B1 = Σ_k A_1^{s-1-k} [(k/s) B0_1 + ((k+1)/s) B1_1],      k = 0 .. s-1.

        The monolithic map is used whatever ``scheme`` (the fixed-point iteration converges to
        it); for the non-linear model the map of its linearisation is returned.

        Returns
        -------
        A : numpy.ndarray
            (n_s, n_s).
        B0, B1 : numpy.ndarray
            (n_s, n_modes).
        """
        m = self.modal
        nm = Newmark(
            m.mass_matrix,
            m.damping_matrix,
            m.stiffness_matrix,
            self.dt,
            self_excited=self._linear_operator,
            beta=self.integrator.beta,
            gamma=self.integrator.gamma,
        )
        a1, b01, b11 = nm.discrete_map()
        s = self.substeps
        a, b0, b1 = np.eye(a1.shape[0]), np.zeros_like(b01), np.zeros_like(b11)
        for k in range(s):  # Horner-like accumulation: after step k, x_k in terms of f_i, f_{i+1}
            b0 = a1 @ b0 + (1 - k / s) * b01 + (1 - (k + 1) / s) * b11
            b1 = a1 @ b1 + (k / s) * b01 + ((k + 1) / s) * b11
            a = a1 @ a
        return a, b0, b1

    def discrete_transfer(self, f) -> np.ndarray:
        """Transfer H_d(f) of the sampled modal force to the sampled q, (n_f, n_modes, n_modes).

        H_d = C (zI - A)⁻¹ (B0 + z B1), z = e^{i2πfΔt_w}, with (A, B0, B1) of
        :meth:`discrete_map` and C the selection of q. Evaluated through the eigendecomposition
        A = V Λ V⁻¹ (one factorisation for all frequencies), verified against direct solves at a
        few frequencies; a direct solve at every frequency is used if that check fails.

        Parameters
        ----------
        f : array_like
            [Hz] frequencies, shape (n_f,).
        """
        f = np.atleast_1d(np.asarray(f, dtype=float))
        a, b0, b1 = self.discrete_map()
        n = self.modal.n_modes
        z = np.exp(2j * np.pi * f * self.dt_wind)
        lam, v = np.linalg.eig(a)
        vi_b0 = np.linalg.solve(v, b0)
        vi_b1 = np.linalg.solve(v, b1)
        cv = v[:n]
        out = np.empty((f.size, n, n), dtype=complex)
        for s0 in range(0, f.size, 512):
            zz = z[s0 : s0 + 512]
            left = cv[None] / (zz[:, None, None] - lam[None, None, :])  # (blk, n, n_s)
            right = vi_b0[None] + zz[:, None, None] * vi_b1[None]  # (blk, n_s, n)
            out[s0 : s0 + 512] = left @ right
        probe = np.unique(np.linspace(0, f.size - 1, min(f.size, 5)).astype(int))
        eye = np.eye(a.shape[0])
        direct = np.stack([np.linalg.solve(zi * eye - a, b0 + zi * b1)[:n] for zi in z[probe]])
        err = np.abs(direct - out[probe]).max() / max(np.abs(direct).max(), 1e-300)
        if not err < 1e-8:
            # ill-conditioned eigenvectors: fall back to one direct solve per frequency
            for i, zi in enumerate(z):
                out[i] = np.linalg.solve(zi * eye - a, b0 + zi * b1)[:n]
        return out

    def _pole_radius(self) -> float:
        """Largest pole radius of the sampled response: the scheme's map and the AR models."""
        a, _, _ = self.discrete_map()
        r = float(np.abs(np.linalg.eigvals(a)).max())
        for gen in self.wind.generators.values():
            r = max(r, float(getattr(gen, "spectral_radius", 0.0)))
        return r

    def modal_load_spectrum(self, f) -> np.ndarray:
        """One-sided spectrum of the sampled modal buffeting force, (n_f, n_modes, n_modes).

        Unit admittance: :meth:`frequency_domain` applies :meth:`admittance_gain` on top.

        S_f(f) = Σ_c G_c S_c(f) G_cᵀ over c = u, w, with the wind generators' own spectra on
        [0, f_N]. For an AR model S_c = 2Δt A⁻¹ L_N L_Nᵀ A^{-H}, A(f) = I - Σ_k Ψ_k e^{-i2πfkΔt},
        evaluated here as 2Δt Z Zᴴ with Z = G_c A⁻¹ L_N (one solve with n_modes right-hand sides
        per frequency instead of forming the n_pts × n_pts S_c). Other generators need a
        ``spectrum(f)`` method (the SRM's target, which its lines sample).

        Parameters
        ----------
        f : array_like
            [Hz] frequencies in [0, f_N], shape (n_f,).
        """
        f = nyquist_frequencies(np.atleast_1d(f), self.dt_wind)
        n, n_pts = self.modal.n_modes, self.modal.n_pts
        out = np.zeros((f.size, n, n), dtype=complex)
        for comp, g in (("u", self._g_u_np), ("w", self._g_w_np)):
            gen = self.wind.generators[comp]
            if hasattr(gen, "psi") and hasattr(gen, "L_N"):
                p = gen.order
                psi = torch.as_tensor(np.array(gen.psi).reshape(p, n_pts * n_pts))
                psi = psi.to(torch.complex128)
                l_n = torch.as_tensor(np.array(gen.L_N)).to(torch.complex128)
                g_t = torch.as_tensor(g.T.copy()).to(torch.complex128)  # (n_pts, n)
                k = np.arange(1, p + 1)
                blk = max(1, (1 << 24) // (16 * n_pts * n_pts))
                for s0 in range(0, f.size, blk):
                    fb = f[s0 : s0 + blk]
                    zk = torch.as_tensor(np.exp(-2j * np.pi * np.outer(fb, k) * gen.dt))
                    a = -(zk @ psi).reshape(fb.size, n_pts, n_pts)
                    a.diagonal(dim1=1, dim2=2).add_(1.0)
                    # Y = G A⁻¹  <=>  Aᵀ Yᵀ = Gᵀ
                    yt = torch.linalg.solve(a.transpose(1, 2), g_t.expand(fb.size, n_pts, n))
                    zt = l_n.T @ yt  # (Y L)ᵀ = Lᵀ Yᵀ, (blk, n_pts, n)
                    s_b = 2.0 * gen.dt * (zt.transpose(1, 2) @ zt.conj())
                    out[s0 : s0 + blk] += s_b.numpy()
            elif hasattr(gen, "spectrum"):
                blk = max(1, (1 << 24) // (8 * n_pts * n_pts))  # 16 MB of cross-spectra at once
                for s0 in range(0, f.size, blk):
                    s_c = np.asarray(gen.spectrum(f[s0 : s0 + blk]))
                    out[s0 : s0 + blk] += g @ s_c @ g.T
            else:
                raise ConfigurationError(
                    expected_given(
                        f"wind generator {comp!r}",
                        "an ARModel or a generator with spectrum(f)",
                        gen,
                    )
                )
        return 0.5 * (out + np.conj(np.swapaxes(out, 1, 2)))

    def admittance_gain(self, f, kind: str = "discrete") -> np.ndarray:
        """|χ|² of the time-domain admittance at f [Hz], shape (n_f,) (ones for unity).

        ``kind="discrete"``: |H_d(e^{i2πfΔt_w})|² of the sampled filter recursion (what the
        simulated forces have exactly); ``"continuous"``: |H(k)|², k = πfB/U.
        """
        f = np.atleast_1d(np.asarray(f, dtype=float))
        filt = self.admittance
        if filt is None:
            return np.ones(f.shape)
        if kind == "discrete":
            h = filt.discrete_transfer(f, self.dt_wind, self.U, self.section.B)
        elif kind == "continuous":
            h = filt(f, self.U, self.section.B)
        else:
            raise UnknownNameError("admittance gain kind", kind, ("discrete", "continuous"))
        return np.abs(h) ** 2

    def load_spectrum_grid(self, n_f: int) -> tuple[np.ndarray, np.ndarray]:
        """Uniform grid f_k = k f_N / n_f [Hz], k = 0..n_f, and :meth:`modal_load_spectrum` on it.

        Returns f (n_f + 1,) and S_f (n_f + 1, n_modes, n_modes); cached per n_f.
        """
        n_f = positive_int("n_f", n_f)
        f = np.linspace(0.0, 0.5 / self.dt_wind, n_f + 1)
        if n_f not in self._load_cache:
            self._load_cache[n_f] = self.modal_load_spectrum(f)
        return f, self._load_cache[n_f]

    def default_n_f(self, tol: float = 1e-12) -> int:
        """Grid size on [0, f_N] for the discrete frequency-domain solution to aliasing ``tol``.

        On M = 2 n_f points per period the trapezoidal sum of the periodic S_q equals
        Σ_j R_q(jM), so the relative error is about r^M for the largest pole radius r
        (:meth:`_pole_radius`): n_f = ln(tol) / (2 ln r), rounded up to a power of two
        (at least 1024).
        """
        r = self._pole_radius()
        if not r < 1:
            raise AeroelasticInstabilityError(
                f"the discrete scheme is unstable at U = {self.U:g} m/s (pole radius {r:.6g}); "
                "no stationary response",
                U=self.U,
                critical_speed=self.critical_speed,
            )
        need = math.log(tol) / (2.0 * math.log(r))
        return max(1024, 1 << math.ceil(math.log2(max(need, 1.0))))

    def frequency_domain(
        self,
        kind: str = "discrete",
        *,
        n_f: int | None = None,
        rtol: float = 1e-5,
        load_spectrum: np.ndarray | None = None,
        f_max: float | None = None,
    ):
        """Frequency-domain solution of this simulation's linear(ised) model.

        Parameters
        ----------
        kind : {"discrete", "continuous", "interpolated"}
            ``"discrete"``: the exact stationary response of the time-stepping scheme (what the
            time-domain statistics estimate); ``"continuous"``: the continuous-time solution with
            the same load spectrum on [0, f_N] (module docstring); ``"interpolated"``: the
            continuous-time response to the force interpolated linearly between the wind
            samples, the limit of ``substeps`` → ∞. That force is Σ_i f_i Λ(t/Δt - i) (Λ the
            hat function), whose one-sided spectrum is sinc⁴(fΔt) S_f(f folded into [0, f_N])
            (the sampled spectrum is periodic and even), integrated up to ``f_max``.
        n_f : int, optional
            Intervals of the uniform grid on [0, f_N] (default :meth:`default_n_f`). For
            ``"continuous"`` and ``"interpolated"`` the load spectrum is tabulated on this grid
            and interpolated linearly between nodes.
        rtol : float, optional
            Quadrature tolerance of the continuous and interpolated solutions.
        load_spectrum : numpy.ndarray, optional
            :meth:`modal_load_spectrum` on the grid f_k = k f_N / n_f, shape
            (n_f + 1, n_modes, n_modes), when already computed (it depends on the modes, the
            section, the wind and U, not on the self-excited model): saves its evaluation.
        f_max : float, optional
            [Hz] upper limit of the ``"interpolated"`` solution (default 8 f_N, 40 Hz at
            Δt = 0.1 s, where sinc⁴ < 3e-6 and the structure's |H|² falls like f⁻⁴). The
            tabulated spectrum has f_max / f_N · n_f intervals.

        Returns
        -------
        BuffetingResponse
            For ``"discrete"``: ``f`` the grid, ``weights`` the trapezoidal weights,
            ``error_estimate`` the normalised difference to the rule on every other node (an
            upper bound of the error of that coarser rule), no background split (NaN).
        """
        from ..analysis.flutter import aeroelastic_modes
        from ..analysis.frequency_domain import (
            BuffetingResponse,
            TabulatedModalLoad,
            buffeting_response,
        )

        kinds = ("discrete", "continuous", "interpolated")
        if kind not in kinds:
            raise UnknownNameError("frequency-domain kind", kind, kinds)
        n_f = self.default_n_f() if n_f is None else positive_int("n_f", n_f)
        if n_f % 2:
            raise ConfigurationError(expected_given("n_f", "an even number of intervals", n_f))
        op = self._linear_operator
        if load_spectrum is None:
            f, s_f = self.load_spectrum_grid(n_f)
        else:
            f = np.linspace(0.0, 0.5 / self.dt_wind, n_f + 1)
            s_f = np.asarray(load_spectrum)
            n = self.modal.n_modes
            if s_f.shape != (n_f + 1, n, n):
                raise ShapeError(
                    expected_given("load_spectrum", f"shape ({n_f + 1}, {n}, {n})", s_f)
                )
        # The filter runs on the samples, so the interpolated force carries its discrete gain.
        gain_kind = "continuous" if kind == "continuous" else "discrete"
        s_f = s_f * self.admittance_gain(f, gain_kind)[:, None, None]
        if kind == "interpolated":
            f_n = float(f[-1])
            top = 8 * f_n if f_max is None else positive("f_max [Hz]", f_max)
            ff = np.linspace(0.0, top, max(1, round(top / f_n)) * n_f + 1)
            fold = np.abs((ff + f_n) % (2 * f_n) - f_n)
            j = np.clip(np.searchsorted(f, fold) - 1, 0, n_f - 1)
            t = ((fold - f[j]) / (f[1] - f[0]))[:, None, None]
            s_i = (s_f[j] * (1 - t) + s_f[j + 1] * t) * (np.sinc(ff * self.dt_wind) ** 4)[
                :, None, None
            ]
            return buffeting_response(
                self.modal,
                TabulatedModalLoad(ff, s_i),
                self_excited=op,
                band=(0.0, top),
                rtol=rtol,
            )
        if kind == "continuous":
            return buffeting_response(
                self.modal,
                TabulatedModalLoad(f, s_f),
                self_excited=op,
                band=(0.0, float(f[-1])),
                rtol=rtol,
            )
        h = self.discrete_transfer(f)
        s_q = h @ s_f @ np.conj(np.swapaxes(h, 1, 2))
        s_q = 0.5 * (s_q + np.conj(np.swapaxes(s_q, 1, 2)))
        w = np.full(f.size, f[1] - f[0])
        w[[0, -1]] *= 0.5
        cov = np.einsum("f,fmn->mn", w, s_q.real)
        w2 = np.zeros(f.size)
        w2[::2] = 2 * (f[1] - f[0])
        w2[[0, -1]] *= 0.5
        cov2 = np.einsum("f,fmn->mn", w2, s_q.real)
        d = np.sqrt(np.abs(np.outer(np.diag(cov), np.diag(cov))))
        with np.errstate(divide="ignore", invalid="ignore"):
            err = float(np.nanmax(np.where(d > 0, np.abs(cov - cov2) / d, 0.0)))
        return BuffetingResponse(
            f=f,
            weights=w,
            modal_psd=s_q,
            load_psd=np.real(np.diagonal(s_f, axis1=1, axis2=2)).copy(),
            covariance=0.5 * (cov + cov.T),
            background_covariance=np.full_like(cov, np.nan),
            error_estimate=err,
            error_estimates={"total": err},
            converged=True,
            band=(0.0, float(f[-1])),
            modes=aeroelastic_modes(self.modal, op),
            structure=self.modal,
            U=self.U,
            n_panels=n_f,
            n_evaluations=f.size,
        )

    # ------------------------------------------------------------------ run
    def run(
        self,
        n_realisations: int,
        n_t: int,
        *,
        batch: int = 64,
        seed: int = 0,
        first_realisation: int = 0,
        chunk_steps: int = 128,
        n_histories: int = 2,
        psd_segment: int | None = None,
        accelerations: bool = False,
        progress: bool = False,
    ) -> BuffetingResult:
        """Simulate ``n_realisations`` records of ``n_t`` recorded wind steps.

        Parameters
        ----------
        n_realisations : int
            Number of independent realisations.
        n_t : int
            Recorded wind steps per realisation (after the burn-in).
        batch : int, optional
            Realisations advanced together.
        seed : int, optional
            Noise seed; realisation r uses the noise of (seed, first_realisation + r).
        first_realisation : int, optional
            Global index of the first realisation (to split a sweep over processes).
        chunk_steps : int, optional
            Wind steps per streamed chunk. The stream's buffers are ≈ 8 (p + 4 chunk_steps)
            · batch · n_pts bytes per component in float64 (≈ 0.6 GB for the Qingzhou case at
            batch 512 and 128 steps); the per-chunk costs are amortised from ~64 steps on.
        n_histories : int, optional
            Number of realisations whose station histories are kept.
        psd_segment : int, optional
            Welch segment length [steps] of the station PSDs (0: no PSDs; default
            min(1024, n_t): 0.1 Hz resolution at Δt = 0.1 s).
        accelerations : bool, optional
            Also accumulate the mean square of the accelerations.
        progress : bool, optional
            Show a tqdm progress bar.
        """
        n_real = positive_int("n_realisations", n_realisations)
        n_t = positive_int("n_t [steps]", n_t)
        batch = positive_int("batch", batch)
        chunk_steps = positive_int("chunk_steps", chunk_steps)
        n_hist = min(int(nonnegative("n_histories", n_histories)), n_real)
        if psd_segment is None:
            psd_segment = min(1024, n_t) if n_t >= 8 else 0
        if psd_segment and not 8 <= psd_segment <= n_t:
            raise ConfigurationError(
                expected_given("psd_segment [steps]", f"0 or 8..n_t = {n_t}", psd_segment)
            )
        n_pts, n_st = self.modal.n_pts, len(self.stations)
        total_steps = self.burn_in + n_t
        t0 = time.perf_counter()
        mean = np.empty((n_real, n_pts, 3))
        msq = np.empty((n_real, n_pts, 3))
        mxa = np.empty((n_real, n_pts, 3))
        acc_msq = np.empty((n_real, n_pts, 3)) if accelerations else None
        acc_max = np.empty((n_real, n_pts, 3)) if accelerations else None
        hist = np.empty((n_t, n_hist, n_st, 3)) if n_hist else None
        welch = StreamingWelch(psd_segment, fs=1.0 / self.dt_wind) if psd_segment else None

        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=n_real * total_steps,
                unit="step",
                unit_scale=True,
                desc=f"U={self.U:g} {self.model}",
            )
        try:
            for r0 in range(0, n_real, batch):
                b = min(batch, n_real - r0)
                out = self._run_batch(
                    b,
                    n_t,
                    seed=seed,
                    first=first_realisation + r0,
                    chunk_steps=chunk_steps,
                    n_hist=max(0, min(n_hist - r0, b)),
                    welch=welch,
                    accelerations=accelerations,
                    bar=bar,
                )
                sl = slice(r0, r0 + b)
                mean[sl], msq[sl], mxa[sl] = out["mean"], out["msq"], out["max"]
                if accelerations:
                    acc_msq[sl], acc_max[sl] = out["acc_msq"], out["acc_max"]
                if out["hist"] is not None:
                    hist[:, r0 : r0 + out["hist"].shape[1]] = out["hist"]
        finally:
            if bar is not None:
                bar.close()
        psd_f, psd = (None, None)
        if welch is not None:
            psd_f, psd = welch.result()
            psd = psd.reshape(len(psd_f), n_st, 3)
        info = {
            "burn_in_rule": "3/sigma_min" if self.burn_in else "none",
            "slowest_decay_rate_per_s": self.slowest_decay_rate,
            "max_growth_rate_per_s": self.max_growth_rate,
            "newmark": {
                "beta": self.integrator.beta,
                "gamma": self.integrator.gamma,
                "scheme": self.integrator.scheme,
                "dt": self.dt,
            },
            "dtype": str(self.dtype).replace("torch.", ""),
            "torch_threads": torch.get_num_threads(),
            "chunk_steps": chunk_steps,
            "critical_speed_m_s": self.critical_speed,
            "wind": self.wind.summary(),
            "admittance": self._admittance_info(),
        }
        return BuffetingResult(
            U=self.U,
            model=self.model,
            dt=self.dt_wind,
            n_t=n_t,
            burn_in=self.burn_in,
            substeps=self.substeps,
            x=self.modal.x.copy(),
            mean=mean,
            mean_square=msq,
            max_abs=mxa,
            static=self.static,
            total=self.total,
            stations=dict(self.stations),
            histories=hist,
            psd_f=psd_f,
            psd=psd,
            acc_mean_square=acc_msq,
            acc_max_abs=acc_max,
            seed=int(seed),
            first_realisation=int(first_realisation),
            wall_seconds=time.perf_counter() - t0,
            info=info,
        )

    def _admittance_info(self) -> dict[str, Any]:
        filt = self.admittance
        if filt is None:
            return {"name": "unity"}
        return {
            "name": "sears_filter",
            "residues": filt.a.tolist(),
            "poles_k": filt.beta.tolist(),
            "rates_per_s": filt.rates(self.U, self.section.B).tolist(),
            "error_vs_exact_sears": filt.error(),
        }

    def _filter(self, x: torch.Tensor, carry: dict) -> torch.Tensor:
        """Pass a chunk (n, b, m) of wind-step samples through the admittance filter.

        ``carry`` holds the filter states and the last raw sample between chunks (empty at the
        start: the states start in the steady state of the first sample).
        """
        if self.admittance is None:
            return x
        y, carry["state"] = self.admittance.apply(
            x,
            self.dt_wind,
            self.U,
            self.section.B,
            state=carry.get("state"),
            w_prev=carry.get("last"),
        )
        carry["last"] = x[-1]
        return y

    def _update_peak(self, peak: torch.Tensor, q: torch.Tensor, block: int) -> None:
        """peak = max(peak, max_t |q_t Φ|) over the steps of q (n, b, n_modes), in time blocks."""
        for t0 in range(0, q.shape[0], block):
            resp = torch.matmul(q[t0 : t0 + block], self._phi)
            lo_v, hi_v = torch.aminmax(resp, dim=0)
            torch.maximum(peak, torch.maximum(hi_v, lo_v.neg_()), out=peak)

    def _run_batch(self, b, n_t, *, seed, first, chunk_steps, n_hist, welch, accelerations, bar):
        n_pts, n_modes = self.modal.n_pts, self.modal.n_modes
        n_st = len(self.stations)
        total_steps = self.burn_in + n_t
        # One extra wind sample: sample 0 is the initial force, the integrator advances from it.
        stream = self.wind.stream(
            b,
            total_steps + 1,
            seed=seed,
            chunk_steps=chunk_steps,
            dtype=self.dtype,
            first_realisation=first,
        )
        moments = _ModalMoments(b, n_modes)
        acc_moments = _ModalMoments(b, n_modes) if accelerations else None
        peak = torch.zeros((b, 3 * n_pts), dtype=self.dtype)
        acc_peak = torch.zeros((b, 3 * n_pts), dtype=self.dtype) if accelerations else None
        # DOF responses for max|·| are formed this many steps at a time (bounded memory).
        peak_block = max(1, _PEAK_BLOCK_ELEMENTS // (b * 3 * n_pts))
        hist = torch.empty((n_t, n_hist, n_st, 3), dtype=torch.float64) if n_hist else None
        tracker = welch.tracker(b, n_st * 3) if welch is not None else None
        need_stations = hist is not None or tracker is not None
        state: NewmarkState | None = None
        last_force = last_wind = None
        carry: dict[str, torch.Tensor] = {}  # admittance filter states between chunks
        step = 0  # wind steps simulated (excluding the initial sample)
        for u, w in stream:
            if self.nonlinear:
                uw = torch.cat([u, w], dim=-1)  # (n, b, 2 n_pts), read by the load per step
                uw = self._filter(uw, carry)
                forces = None
            else:
                uw = None
                # f = u G_uᵀ + w G_wᵀ as two GEMMs over all (step, realisation) rows
                forces = torch.matmul(u, self._g_u)
                forces.view(-1, n_modes).addmm_(w.reshape(-1, n_pts), self._g_w)
                forces = self._filter(forces, carry)
            if state is None:
                if self.nonlinear:
                    q_start = self.static.q if self.total else np.zeros(n_modes)
                    q0 = torch.as_tensor(q_start, dtype=self.dtype).expand(b, n_modes)
                    self._chunk_first_step = 0
                    self._wind_chunk = uw[:1]
                    f0 = torch.zeros((b, n_modes), dtype=self.dtype)
                    state = self.integrator.initial_state(b, q0=q0.clone(), force0=f0)
                    last_wind = uw[0]
                    uw = uw[1:]
                else:
                    state = self.integrator.initial_state(b, force0=forces[0])
                    last_force = forces[0]
                    forces = forces[1:]
                n = u.shape[0] - 1
                if n == 0:
                    continue
            else:
                n = u.shape[0]
            if self.nonlinear:
                self._wind_chunk = self._fine(uw, last_wind)
                self._chunk_first_step = state.step + 1
                fine_forces = torch.zeros((n * self.substeps, b, n_modes), dtype=self.dtype)
                last_wind = uw[-1]
            else:
                fine_forces = self._fine(forces, last_force)
                last_force = forces[-1]
            try:
                state, traj = self.integrator.run(fine_forces, state, accelerations=accelerations)
            except AeroelasticInstabilityError as exc:
                raise AeroelasticInstabilityError(
                    f"response diverged at U = {self.U:g} m/s, model {self.model!r}, "
                    f"t = {exc.time:.6g} s after the start (realisations {first}..{first + b - 1})"
                    f": {exc}",
                    U=self.U,
                    time=exc.time,
                    critical_speed=self.critical_speed,
                ) from exc
            # Record only after the burn-in, at the wind samples.
            lo = max(0, self.burn_in - step)
            if lo < n:
                s = self.substeps
                qr = traj.q[s - 1 + s * lo :: s]  # (n_rec, b, n_modes)
                moments.update(qr)
                self._update_peak(peak, qr, peak_block)
                if accelerations:
                    ar = traj.q_ddot[s - 1 + s * lo :: s]
                    acc_moments.update(ar)
                    self._update_peak(acc_peak, ar, peak_block)
                if need_stations:
                    st = torch.matmul(qr, self._phi_st)  # (n_rec, b, n_st·3)
                    rec0 = step + lo - self.burn_in
                    if hist is not None:
                        hist[rec0 : rec0 + st.shape[0]] = st[:, :n_hist].reshape(
                            st.shape[0], n_hist, n_st, 3
                        )
                    if tracker is not None:
                        tracker.update(st)
            step += n
            if bar is not None:
                bar.update(n * b)
        if tracker is not None:
            welch.add(tracker)
        out = {
            "mean": moments.mean(self._phi64).reshape(b, n_pts, 3).numpy(),
            "msq": moments.mean_square(self._phi64).reshape(b, n_pts, 3).numpy(),
            "max": peak.double().reshape(b, n_pts, 3).numpy(),
            "hist": None if hist is None else hist.numpy(),
        }
        if accelerations:
            out["acc_msq"] = acc_moments.mean_square(self._phi64).reshape(b, n_pts, 3).numpy()
            out["acc_max"] = acc_peak.double().reshape(b, n_pts, 3).numpy()
        return out


# Elements of one block of DOF responses formed for the max |·| statistic (8 MB in float64).
_PEAK_BLOCK_ELEMENTS = 1 << 20


class _ModalMoments:
    """Per-realisation time sums Σ q and Σ q qᵀ of modal coordinates (float64 accumulators).

    Any linear response r = φᵀ q then has the time mean φᵀ Σq / n and the mean square
    φᵀ (Σ q qᵀ) φ / n, identical in exact arithmetic to accumulating r and r² directly.
    """

    def __init__(self, batch: int, n_modes: int):
        self.count = 0
        self.s1 = torch.zeros((batch, n_modes), dtype=torch.float64)
        self.s2 = torch.zeros((batch, n_modes, n_modes), dtype=torch.float64)

    def update(self, q: torch.Tensor) -> None:
        """Add the steps of q, shape (n_t, batch, n_modes)."""
        if q.shape[0] == 0:
            return
        qb = q.to(torch.float64).transpose(0, 1)  # (batch, n_t, n_modes)
        self.s1 += qb.sum(1)
        self.s2.baddbmm_(qb.transpose(1, 2), qb)
        self.count += q.shape[0]

    def mean(self, phi: torch.Tensor) -> torch.Tensor:
        """Time means of the responses φ (n_modes, n_dof), shape (batch, n_dof)."""
        return (self.s1 / self.count) @ phi

    def mean_square(self, phi: torch.Tensor) -> torch.Tensor:
        """Mean squares of the responses φ (n_modes, n_dof), shape (batch, n_dof)."""
        return ((self.s2 / self.count) @ phi * phi).sum(1)
