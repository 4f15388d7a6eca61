"""Coupled streaming buffeting simulation: wind → loads → modal Newmark → statistics.

One :class:`BuffetingSimulation` couples, for one mean wind speed U,

* a :class:`~torchbuffet.wind.WindSimulator` (AR or SRM streams of u and w at the load points),
* the buffeting loads of a :class:`~torchbuffet.aero.SectionAero` (quasi-steady, Eq. 5.3/5.4 with
  ERRATA 3), projected to modal forces f_b = G_u u + G_w w with the tributary lengths,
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
  non-linear quasi-steady model simulates the total response, starting from the static one.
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

References
----------
Thesis Sections 5.2-5.3 and 6.4; ERRATA 3, 6, 10.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .._checks import nonnegative, positive, positive_int
from ..aero.buffeting import modal_buffeting_matrices, modal_mean_forces
from ..aero.section import SectionAero
from ..aero.self_excited import LinearSelfExcited, QuasiSteadyNonlinear
from ..analysis.stats import RunningMoments, StreamingWelch
from ..errors import AeroelasticInstabilityError, ConfigurationError, ShapeError, expected_given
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
        True if the simulated response includes the mean (non-linear model).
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

        The realisations are independent, so SE(σ²) = sd_r(ms_r)/√R; by the delta method
        SE(σ) = SE(σ²)/(2σ).
        """
        r = self.n_realisations
        if r < 2:
            return np.full(self.mean.shape[1:], np.nan)
        se_var = self.mean_square.std(0, ddof=1) / math.sqrt(r)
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
        for name in ("histories", "psd_f", "psd", "acc_mean_square"):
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
        reference : tuple (f [Hz], S), optional
            A frequency-domain solution to draw on top.
        mark : sequence of float, optional
            [Hz] frequencies to mark (e.g. the modal frequencies).
        """
        import matplotlib.pyplot as plt

        if self.psd is None:
            raise ConfigurationError("no PSDs were recorded (psd_segment = 0)")
        name, _, s = self._station(station)
        k = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.5))
        ax.loglog(self.psd_f[1:], self.psd[1:, s, k], lw=0.9, label=label)
        if reference is not None:
            ax.loglog(reference[0], reference[1], "k--", lw=0.9, label="frequency domain")
        for fm in mark or ():
            ax.axvline(fm, color="0.7", lw=0.6, zorder=0)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"S [{_UNITS[component]}²/Hz]")
        ax.set_title(f"{_LABELS[component]} at {name}, U = {self.U:g} m/s")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        return ax

    def plot_envelope(self, component: str, *, ax=None, include_static: bool = True):
        """Maxima of one component along the span (Figs. 6.23-6.24)."""
        import matplotlib.pyplot as plt

        k = COMPONENTS.index(component)
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3))
        env = self.envelope()
        base = self.static.displacement[:, k] if (include_static and not self.total) else 0.0
        ax.plot(self.x, base + env["mean_peak"][:, k], label="mean of peaks")
        ax.plot(self.x, base + env["max"][:, k], "--", label="largest peak")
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
    critical_speed : float, optional
        [m/s] flutter speed, when known, quoted by the stability pre-check.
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
        critical_speed: float | None = None,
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
        self.model = (
            "quasi_steady_nonlinear"
            if self.nonlinear
            else ("none" if linear is None else (linear.model or "linear"))
        )

        # Modal influence of the turbulence (unit admittance, tributary lengths included).
        g_u, g_w = modal_buffeting_matrices(section, modal, self.U)
        self._g = torch.as_tensor(np.concatenate([g_u, g_w], axis=1).T.copy(), dtype=dtype)
        # Shapes as one (n_modes, 3 n_pts) matrix: response[..., i, c] = q @ phi[:, 3 i + c].
        phi = np.transpose(modal.shapes, (2, 0, 1)).reshape(modal.n_modes, 3 * n_pts)
        self._phi = torch.as_tensor(phi.copy(), dtype=dtype)
        self._phi_st = torch.as_tensor(
            modal.shapes[list(self.stations.values())].transpose(2, 0, 1).copy(), dtype=dtype
        )  # (n_modes, n_st, 3)

        self.static = static_response(modal, section, self.U, self_excited=linear)
        if self.nonlinear:
            self.static = static_response(
                modal, section, self.U, self_excited=self_excited.linearise(modal)
            )

        # Stability of the coupled linear(ised) system, and the slowest decay for the burn-in.
        lin = self_excited.linearise(modal) if self.nonlinear else linear
        op = (
            lin
            if lin is not None
            else LinearSelfExcited(
                U=self.U,
                stiffness=np.zeros((modal.n_modes,) * 2),
                damping=np.zeros((modal.n_modes,) * 2),
            )
        )
        eig = np.linalg.eigvals(
            op.state_matrix(modal.mass_matrix, modal.damping_matrix, modal.stiffness_matrix)
        )
        self.max_growth_rate = float(eig.real.max())
        if self.max_growth_rate >= 0:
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
            # Oscillatory and real (lag-state) eigenvalues alike: the slowest one governs.
            decay = float((-eig.real).min())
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
        self._wind_chunk: torch.Tensor | None = None  # current (n_sub, b, 2 n_pts) for the load

    # ------------------------------------------------------------------ helpers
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

    # ------------------------------------------------------------------ run
    def run(
        self,
        n_realisations: int,
        n_t: int,
        *,
        batch: int = 64,
        seed: int = 0,
        first_realisation: int = 0,
        chunk_steps: int = 256,
        n_histories: int = 2,
        psd_segment: int = 1024,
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
            Wind steps per streamed chunk (memory ∝ chunk_steps · batch · n_pts).
        n_histories : int, optional
            Number of realisations whose station histories are kept.
        psd_segment : int, optional
            Welch segment length [steps] of the station PSDs (0: no PSDs).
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
                    acc_msq[sl] = out["acc_msq"]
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
            "wind": self.wind.summary(),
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
            total=self.nonlinear,
            stations=dict(self.stations),
            histories=hist,
            psd_f=psd_f,
            psd=psd,
            acc_mean_square=acc_msq,
            seed=int(seed),
            first_realisation=int(first_realisation),
            wall_seconds=time.perf_counter() - t0,
            info=info,
        )

    def _run_batch(self, b, n_t, *, seed, first, chunk_steps, n_hist, welch, accelerations, bar):
        n_pts, n_modes = self.modal.n_pts, self.modal.n_modes
        st_idx = list(self.stations.values())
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
        stats = RunningMoments()
        acc_stats = RunningMoments() if accelerations else None
        hist = torch.empty((n_t, n_hist, len(st_idx), 3), dtype=torch.float64) if n_hist else None
        tracker = welch.tracker(b, len(st_idx) * 3) if welch is not None else None
        state: NewmarkState | None = None
        last_force = last_wind = None
        step = 0  # wind steps simulated (excluding the initial sample)
        for u, w in stream:
            uw = torch.cat([u, w], dim=-1)  # (n, b, 2 n_pts)
            forces = torch.matmul(uw, self._g) if not self.nonlinear else None
            if state is None:
                if self.nonlinear:
                    q0 = torch.as_tensor(self.static.q, dtype=self.dtype).expand(b, n_modes)
                    self._chunk_first_step = 0
                    self._wind_chunk = uw[:1]
                    f0 = torch.zeros((b, n_modes), dtype=self.dtype)
                    state = self.integrator.initial_state(b, q0=q0.clone(), force0=f0)
                else:
                    state = self.integrator.initial_state(b, force0=forces[0])
                last_force = None if self.nonlinear else forces[0]
                last_wind = uw[0]
                uw = uw[1:]
                forces = None if forces is None else forces[1:]
                if uw.shape[0] == 0:
                    continue
            n = uw.shape[0]
            if self.nonlinear:
                self._wind_chunk = self._fine(uw, last_wind)
                self._chunk_first_step = state.step + 1
                fine_forces = torch.zeros((n * self.substeps, b, n_modes), dtype=self.dtype)
            else:
                fine_forces = self._fine(forces, last_force)
                last_force = forces[-1]
            last_wind = uw[-1]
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
            q = traj.q[self.substeps - 1 :: self.substeps]  # at the wind samples, (n, b, n_modes)
            # Record only after the burn-in.
            lo = max(0, self.burn_in - step)
            if lo < n:
                qr = q[lo:]
                resp = torch.matmul(qr, self._phi).reshape(qr.shape[0], b, n_pts, 3)
                stats.update(resp)
                if accelerations:
                    a = traj.q_ddot[self.substeps - 1 :: self.substeps][lo:]
                    acc_stats.update(torch.matmul(a, self._phi).reshape(a.shape[0], b, n_pts, 3))
                st = torch.einsum("tbm,msc->tbsc", qr, self._phi_st)
                rec0 = step + lo - self.burn_in
                if hist is not None:
                    hist[rec0 : rec0 + st.shape[0]] = st[:, :n_hist].double()
                if tracker is not None:
                    tracker.update(st.reshape(st.shape[0], b, -1))
            step += n
            if bar is not None:
                bar.update(n * b)
        if tracker is not None:
            welch.add(tracker)
        out = {
            "mean": stats.mean.reshape(b, n_pts, 3).numpy(),
            "msq": (stats.rms.reshape(b, n_pts, 3) ** 2).numpy(),
            "max": stats.max_abs.reshape(b, n_pts, 3).numpy(),
            "hist": None if hist is None else hist.numpy(),
        }
        if accelerations:
            out["acc_msq"] = (acc_stats.rms.reshape(b, n_pts, 3) ** 2).numpy()
        return out
