"""The Hydra front door: ``torchbuffet`` composes the engine from ``conf/`` and runs a job.

This is the only module that imports Hydra or OmegaConf. It turns the configuration into the
plain objects of the engine (ModalModel, SectionAero, WindField/WindSimulator, a self-excited
operator, BuffetingSimulation) and writes the results of a run into Hydra's output folder.

Jobs (``job=...``)
------------------
``buffeting`` (default)
    Monte Carlo time-domain buffeting of the bridge at the mean speed ``U`` with the chosen
    self-excited model, cross-checked against the frequency-domain solution driven by the AR
    models' own spectra. Writes ``results.json`` (digest), ``results.npz`` (arrays) and figures.
``wind``
    The wind field alone: order selection and Figs. 6.10-6.14 with their targets.

Usage::

    torchbuffet                                              # Qingzhou, U = 42 m/s, rational
    torchbuffet U=28 self_excited=quasi_steady mc.n_realisations=256
    torchbuffet -m U=24,28,32,36 self_excited=none,quasi_steady,rational   # sweep + summary
    torchbuffet +experiment=fig634                           # the thesis's Fig. 6.34 sweep
    torchbuffet +experiment=wind                             # the wind field alone
    torchbuffet +experiment=quick                            # a smoke run in seconds
    torchbuffet aero.admittance=sears                        # Sears admittance (rational filter)

After a multirun, :class:`AggregateSweep` (a Hydra callback, conf/hydra/default.yaml) gathers the
jobs' ``results.json`` into ``sweep_summary.json`` and ``rms_vs_speed.png`` in the sweep folder.
"""

from __future__ import annotations

import json
import logging
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from .errors import ConfigurationError, expected_given

__all__ = ["AggregateSweep", "build", "main", "run"]

log = logging.getLogger("torchbuffet")

_DTYPES = {"float64": torch.float64, "float32": torch.float32}


# ====================================================================== composition
def build_modal(cfg: DictConfig):
    """The ModalModel of ``cfg.bridge``: the built-in Qingzhou model or a user file."""
    from .structure.modal import ModalModel

    b = cfg.bridge
    if b.get("modal_file"):
        path = Path(b.modal_file)
        if path.is_dir():
            modal = ModalModel.from_csv(path / "modes.csv", path / "shapes.csv", name=path.name)
        else:
            modal = ModalModel.load(path)
        if b.n_modes:
            modal = modal.select(slice(0, int(b.n_modes)))
    elif b.name == "qingzhou":
        from .structure.bridges.qingzhou import qingzhou_modal_model

        modal = qingzhou_modal_model(
            case=1 if b.prestressed else 2, n_modes=b.n_modes, f_max=b.f_max
        )
    else:
        raise ConfigurationError(
            expected_given("bridge.name", "'qingzhou' or a bridge.modal_file", b.name)
        )
    d = b.damping
    if d.kind == "thesis_rayleigh":
        from .structure.modal import THESIS_RAYLEIGH

        modal = modal.with_rayleigh(*THESIS_RAYLEIGH)
    elif d.kind == "rayleigh":
        modal = modal.with_rayleigh(float(d.alpha), float(d.beta))
    elif d.kind == "modal":
        modal = modal.with_damping(float(d.ratio))
    else:
        raise ConfigurationError(
            expected_given(
                "bridge.damping.kind", "'thesis_rayleigh', 'rayleigh' or 'modal'", d.kind
            )
        )
    return modal


def build_section(cfg: DictConfig):
    """The SectionAero of ``cfg.aero``."""
    from .aero.section import SectionAero

    return SectionAero.qingzhou(rho=float(cfg.aero.rho), drag_reference=cfg.aero.drag_reference)


def build_wind(cfg: DictConfig, modal, U: float, n_t: int | None = None):
    """The WindField at the modal load points and its WindSimulator.

    ``wind.method``: "ar" (the fitted AR models) or "srm" (the spectral representation method,
    which synthesises whole records of up to ``n_t`` steps).
    """
    from .wind import WindField, WindSimulator

    w = cfg.wind
    c = w.coherence
    field = WindField.qingzhou(
        U,
        n_pts=modal.n_pts,
        deck_length=float(modal.x[-1] - modal.x[0]) or 1.0,
        z=float(np.mean(modal.coordinates[:, 2]))
        if cfg.bridge.get("modal_file")
        else float(w.deck_height),
        z0=float(w.z0),
        K=w.davenport_K,
        w_spectrum=w.w_spectrum,
        Cx=float(c.Cx),
        Cy=float(c.Cy),
        Cz=float(c.Cz),
        C_w=float(c.C_w),
    )
    if w.u_spectrum != "davenport":
        raise ConfigurationError(
            expected_given("wind.u_spectrum", "'davenport' for the Qingzhou field", w.u_spectrum)
        )
    field = field.with_points(modal.coordinates)
    method = w.get("method", "ar")
    if method == "srm":
        if n_t is None:  # the record and its initial sample; the burn-in may need more
            n_t = int(cfg.mc.n_t) + 1
        return field, WindSimulator.from_field(
            field,
            float(w.dt),
            method="srm",
            n_t=int(n_t),
            srm_indexing=w.get("srm_indexing", "double"),
        )
    if method != "ar":
        raise ConfigurationError(expected_given("wind.method", "'ar' or 'srm'", method))
    order = w.ar_order if isinstance(w.ar_order, str) else int(w.ar_order)
    sim = WindSimulator.from_field(
        field,
        float(w.dt),
        order=order,
        p_max=int(w.p_max),
        f_max=w.f_max,
    )
    return field, sim


def build_self_excited(cfg: DictConfig, modal, section, U: float):
    """The self-excited model of ``cfg.self_excited`` at speed U (None for ``none``)."""
    from .aero.self_excited import build_self_excited as _build

    se = cfg.self_excited
    name = se.name
    if name == "none":
        return None
    opts: dict[str, Any] = {}
    if name == "quasi_steady":
        opts = {"discretisation": se.discretisation, "lateral": bool(se.lateral)}
    elif name == "rational":
        opts = {"rfa": fit_rfa(cfg), "discretisation": se.discretisation, "lateral": se.lateral}
    elif name == "quasi_steady_nonlinear":
        opts = {"coefficients": se.coefficients}
    return _build(name, modal, section, U, **opts)


_RFA_CACHE: dict[str, Any] = {}


def fit_rfa(cfg: DictConfig):
    """The rational-function fit of the configured flutter derivatives (cached per process)."""
    from .aero.flutter_derivatives import qingzhou_flutter_derivatives
    from .aero.rational import fit_rational

    d, r = cfg.aero.derivatives, cfg.aero.rfa
    key = json.dumps([OmegaConf.to_container(d), OmegaConf.to_container(r)], sort_keys=True)
    if key not in _RFA_CACHE:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=UserWarning)
            derivs = qingzhou_flutter_derivatives(
                float(d.attack_angle), extrapolation=d.extrapolation, h4_a4=d.h4_a4
            )
        _RFA_CACHE[key] = fit_rational(
            derivs, n_lags=int(r.n_lags), apparent_mass=bool(r.apparent_mass), poles=r.poles
        )
    return _RFA_CACHE[key]


def _flutter_speed(cfg, modal, section) -> float | None:
    """Critical speed of the configured linear(ised) model by state-space eigenvalues."""
    from .analysis.flutter import state_space_flutter

    name = cfg.self_excited.name
    if name == "none":
        return None
    lo, hi, n = cfg.flutter.speeds

    def factory(U):
        op = build_self_excited(cfg, modal, section, U)
        return op.linearise(modal) if name == "quasi_steady_nonlinear" else op

    res = state_space_flutter(modal, factory, np.linspace(float(lo), float(hi), int(n)))
    return None if res.critical_speed is None else float(res.critical_speed)


def build(cfg: DictConfig) -> dict[str, Any]:
    """Compose the engine objects of a buffeting job from the configuration."""
    from .aero.buffeting import time_domain_admittance
    from .dynamics.simulate import BuffetingSimulation

    U = float(cfg.U)
    if not U > 0:
        raise ConfigurationError(expected_given("U [m/s]", "a value > 0", cfg.U))
    if cfg.dtype not in _DTYPES:
        raise ConfigurationError(expected_given("dtype", "'float64' or 'float32'", cfg.dtype))
    adm = cfg.aero.get("admittance", "unity")
    try:
        admittance = time_domain_admittance(adm, n_poles=int(cfg.aero.get("sears_poles", 3)))
    except ConfigurationError as exc:
        raise ConfigurationError(f"aero.admittance = {adm!r}: {exc}") from exc
    t0 = time.perf_counter()
    modal = build_modal(cfg)
    section = build_section(cfg)
    t_modal = time.perf_counter() - t0
    field, wind = build_wind(cfg, modal, U)
    t_wind = time.perf_counter() - t0 - t_modal
    se = build_self_excited(cfg, modal, section, U)
    critical = _flutter_speed(cfg, modal, section)
    s = cfg.solver
    stations = None
    if cfg.mc.stations:
        stations = {f"point {int(p)}": int(p) - 1 for p in cfg.mc.stations}

    def simulation(wind):
        return BuffetingSimulation(
            modal,
            section,
            wind,
            U,
            self_excited=se,
            substeps=int(s.substeps),
            burn_in=s.burn_in,
            stations=stations,
            beta=float(s.beta),
            gamma=float(s.gamma),
            scheme=s.scheme,
            rtol=None if s.rtol is None else float(s.rtol),
            max_iter=int(s.max_iter),
            dtype=_DTYPES[cfg.dtype],
            critical_speed=critical,
            admittance=admittance,
        )

    sim = simulation(wind)
    if cfg.wind.get("method", "ar") == "srm":
        # The SRM synthesises whole records of up to its FFT length (the power of two above
        # the length asked for): they must also cover the burn-in, known only now.
        needed = sim.burn_in + int(cfg.mc.n_t) + 1
        if any(g.n_fft < needed for g in wind.generators.values()):
            t1 = time.perf_counter()
            field, wind = build_wind(cfg, modal, U, n_t=needed)
            t_wind += time.perf_counter() - t1
            sim = simulation(wind)
    return {
        "modal": modal,
        "section": section,
        "field": field,
        "wind": wind,
        "self_excited": se,
        "critical_speed": critical,
        "simulation": sim,
        "build_seconds": {"modal": t_modal, "wind": t_wind, "total": time.perf_counter() - t0},
    }


# ====================================================================== jobs
def _wind_method(wind) -> str:
    """ "ar" when every generator is an AR model (its own spectra S_AR exist), else "srm"."""
    return "ar" if all(hasattr(g, "psi") for g in wind.generators.values()) else "srm"


def _frequency_domain(objs: dict[str, Any], result) -> dict[str, Any]:
    """Frequency-domain RMS and PSDs at the stations, driven by the wind generators' spectra.

    AR models: their own spectra S_AR on [0, f_N] (ERRATA 15); SRM: the target it samples, on
    [0, f_N].
    """
    from .aero.self_excited import QuasiSteadyNonlinear
    from .analysis.frequency_domain import buffeting_response, wind_buffeting_load

    modal, section, wind = objs["modal"], objs["section"], objs["wind"]
    se = objs["self_excited"]
    if isinstance(se, QuasiSteadyNonlinear):
        se = se.linearise(modal)
    # The spectra the time-domain forces actually have, on [0, f_N], with the time domain's own
    # admittance (the Sears filter's rational H, or unity).
    sim = objs["simulation"]
    admittance = sim.admittance if sim.admittance is not None else "unity"
    f_n = 0.5 / wind.dt
    srm = _wind_method(wind) == "srm"

    def wind_load(adm):
        if srm:
            return wind_buffeting_load(
                modal,
                section,
                objs["field"],
                result.U,
                spectra="target",
                band=(0.0, f_n),
                admittance=adm,
            )
        return wind_buffeting_load(modal, section, wind, result.U, spectra="ar", admittance=adm)

    t0 = time.perf_counter()
    load = wind_load(admittance)
    fd = buffeting_response(modal, load, self_excited=se, band=(0.0, f_n))
    idx = list(result.stations.values())
    rms = fd.rms(points=idx)  # (n_st, 3) for (p, h, θ)
    order = np.argsort(fd.f)
    phys = fd.physical_psd(idx)[order]  # (n_f, n_st, 3) on the adaptive quadrature nodes
    f = fd.f[order]
    psd = {name: phys[:, k] for k, name in enumerate(result.stations)}
    seconds = time.perf_counter() - t0
    # The exact stationary response of the time-stepping scheme itself (Newmark's bilinear warping
    # and the linear interpolation of the forces between wind samples included): what the Monte
    # Carlo statistics estimate, so TD / discrete FD - 1 is Monte Carlo error only.
    t0 = time.perf_counter()
    fd_d = sim.frequency_domain("discrete")
    rms_d = fd_d.rms(points=idx)
    phys_d = fd_d.physical_psd(idx)  # (n_f, n_st, 3) on the uniform grid
    psd_d = {name: phys_d[:, k] for k, name in enumerate(result.stations)}
    seconds_d = time.perf_counter() - t0
    rms_exact = None
    if sim.admittance is not None:
        # The physics the filter approximates: the exact Sears function in the same analysis.
        rms_exact = buffeting_response(
            modal, wind_load("sears"), self_excited=se, band=(0.0, f_n)
        ).rms(points=idx)

    def table(r):
        return {
            name: dict(zip(("p", "h", "theta"), map(float, r[k])))
            for k, name in enumerate(result.stations)
        }

    out = {
        "rms": table(rms),
        "rms_discrete": table(rms_d),
        "error_estimate": float(fd.error_estimate),
        "seconds": seconds,
        "seconds_discrete": seconds_d,
        "f": f,
        "psd": psd,
        "f_discrete": fd_d.f,
        "psd_discrete": psd_d,
        "note": (
            (
                "input: the target spectra on [0, f_N] that the SRM samples"
                if srm
                else "input: the AR models' own spectra S_AR on [0, f_N] (ERRATA 15)"
            )
            + "; 'rms': continuous-"
            "time H(ω) (independent analysis module); 'rms_discrete': the time-stepping scheme's "
            "exact stationary response"
            + (
                "; both with the time domain's Sears filter as admittance, 'rms_exact_sears' "
                "with the exact Sears function (the filter's modelling error)"
                if rms_exact is not None
                else ""
            )
        ),
    }
    if rms_exact is not None:
        out["rms_exact_sears"] = table(rms_exact)
    return out


def run_buffeting(cfg: DictConfig, out: Path) -> dict[str, Any]:
    """The main job (module docstring); returns the digest written to results.json."""
    objs = build(cfg)
    sim, modal = objs["simulation"], objs["modal"]
    log.info(modal.summary())
    log.info(objs["wind"].summary())
    if objs["critical_speed"] is not None:
        log.info(
            "critical (flutter) speed of %s: %.1f m/s",
            cfg.self_excited.name,
            objs["critical_speed"],
        )
    mc = cfg.mc
    result = sim.run(
        int(mc.n_realisations),
        int(mc.n_t),
        batch=int(mc.batch),
        seed=int(mc.seed),
        first_realisation=int(mc.first_realisation),
        chunk_steps=int(mc.chunk_steps),
        n_histories=int(mc.n_histories),
        psd_segment=int(mc.psd_segment),
        accelerations=bool(mc.accelerations),
        progress=bool(cfg.progress),
    )
    result.save(out)
    log.info(result.summary())
    digest = result.to_dict()
    fd = None
    if cfg.outputs.frequency_domain:
        fd = _frequency_domain(objs, result)
        keys = ("rms", "rms_discrete", "rms_exact_sears", "error_estimate", "seconds")
        keys += ("seconds_discrete", "note")
        digest["frequency_domain"] = {k: fd[k] for k in keys if k in fd}
        for key, ref in (("td_over_fd", "rms"), ("td_over_fd_discrete", "rms_discrete")):
            digest[key] = {
                name: {
                    c: result.at(name)[c]["rms"] / fd[ref][name][c]
                    if fd[ref][name][c] > 0
                    else None
                    for c in ("p", "h", "theta")
                }
                for name in result.stations
            }
    digest["config"] = OmegaConf.to_container(cfg, resolve=True)
    digest["modal"] = {
        "frequencies_hz": modal.frequencies.tolist(),
        "damping_ratios": modal.damping_ratios.tolist(),
        "types": list(modal.mode_types),
    }
    digest["wind_method"] = _wind_method(objs["wind"])
    digest["ar_orders"] = {c: getattr(g, "order", None) for c, g in objs["wind"].generators.items()}
    digest["critical_speed"] = objs["critical_speed"]
    digest["build_seconds"] = objs["build_seconds"]
    (out / "results.json").write_text(json.dumps(digest, indent=2, default=float))
    if cfg.outputs.figures:
        from .plots import response_figures

        response_figures(result, out / "figures", frequency_domain=fd, modal=modal)
    for name in result.stations:
        st = result.at(name)
        line = ", ".join(
            f"{c} {v['rms']:.4g} ± {v['rms_standard_error']:.2g} {v['unit']}"
            + (
                f" (FD {fd['rms'][name][c]:.4g}, scheme {fd['rms_discrete'][name][c]:.4g})"
                if fd is not None
                else ""
            )
            for c, v in st.items()
        )
        print(f"U = {result.U:g} m/s, {result.model}, {name}: RMS {line}")
        if fd is not None and "rms_exact_sears" in fd:
            exact = ", ".join(f"{c} {v:.4g}" for c, v in fd["rms_exact_sears"][name].items())
            print(f"    FD with the exact Sears function (the filter's error): {exact}")
    print(f"results in {out}")
    return digest


def run_wind(cfg: DictConfig, out: Path) -> dict[str, Any]:
    """The wind job: order selection and the Figs. 6.10-6.14 analogues."""
    from .dynamics.simulate import default_stations
    from .plots import wind_validation_figures
    from .wind import WindSimulator

    modal = build_modal(cfg)
    field, sim = build_wind(cfg, modal, float(cfg.U))
    selections = dict(sim.selections)
    mc = cfg.mc
    n_real = min(int(mc.n_realisations), 64)
    u, w = sim.simulate(n_real, int(mc.n_t), seed=int(mc.seed))
    st = default_stations(modal)
    mid, quarter = st["mid-span"], st["quarter-span"]
    points = [mid, mid - 1, quarter]
    wind_validation_figures(
        field, sim, u.numpy(), w.numpy(), out / "figures", points=points, selections=selections
    )
    digest = {
        "U": float(cfg.U),
        "field": field.notes,
        "method": cfg.wind.get("method", "ar"),
        "orders": {c: getattr(g, "order", None) for c, g in sim.generators.items()},
        "sigma_target_nyquist": {c: float(field.sigma(c, dt=sim.dt)[mid]) for c in ("u", "w")},
        "sigma_simulated": {"u": float(u[:, :, mid].std()), "w": float(w[:, :, mid].std())},
        "selection": {
            c: {"p_aic": s.p_aic, "p_fidelity": s.p_fidelity} for c, s in selections.items()
        },
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    assert isinstance(sim, WindSimulator)
    (out / "results.json").write_text(json.dumps(digest, indent=2, default=float))
    print(sim.summary())
    print(f"results in {out}")
    return digest


JOBS = {"buffeting": run_buffeting, "wind": run_wind}


def run(cfg: DictConfig, out: str | Path | None = None) -> dict[str, Any]:
    """Run the job of a composed configuration (usable without Hydra's runner, e.g. in tests)."""
    if out is None:
        from hydra.core.hydra_config import HydraConfig

        out = HydraConfig.get().runtime.output_dir
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))  # the front door may set it; the engine never does
    job = cfg.get("job", "buffeting")
    if job not in JOBS:
        raise ConfigurationError(expected_given("job", f"one of {sorted(JOBS)}", job))
    return JOBS[job](cfg, out)


# ====================================================================== sweeps
class AggregateSweep(Callback):
    """After a multirun, gather each job's ``results.json`` into a sweep summary and Fig. 6.34."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        summarise_sweep(Path(config.hydra.sweep.dir))


def summarise_sweep(sweep_dir: Path) -> dict[str, Any] | None:
    """Write ``sweep_summary.json`` and ``rms_vs_speed.png`` for a sweep folder."""
    from .plots import sweep_figure

    rows = []
    for path in sorted(sweep_dir.glob("*/results.json")):
        d = json.loads(path.read_text())
        if "stations" not in d:
            continue
        for name, st in d["stations"].items():
            for c in ("p", "h", "theta"):
                fd = d.get("frequency_domain", {}).get("rms", {}).get(name, {}).get(c)
                rows.append(
                    {
                        "U": d["U"],
                        "model": d["model"].split("/")[0],
                        "station": name,
                        "component": c,
                        "rms": st[c]["rms"],
                        "rms_standard_error": st[c]["rms_standard_error"],
                        "fd_rms": fd,
                        "job": path.parent.name,
                    }
                )
    if not rows:
        return None
    summary: dict[str, Any] = {"rows": rows}
    mid = [r for r in rows if r["station"] == "mid-span" and r["component"] == "h"]
    by = {(r["model"], r["U"]): r for r in mid}
    ratios = {}
    for (m, U), r in by.items():
        if m == "rational" and ("quasi_steady", U) in by:
            q = by[("quasi_steady", U)]
            ratios[str(U)] = r["rms"] / q["rms"]
    summary["rational_over_quasi_steady_mid_span_h"] = ratios
    (sweep_dir / "sweep_summary.json").write_text(json.dumps(summary, indent=2))
    if mid:
        sweep_figure(mid, sweep_dir / "rms_vs_speed.png")
    return summary


# ====================================================================== entry point
def main() -> None:
    """Console entry point ``torchbuffet``."""
    import hydra

    @hydra.main(version_base=None, config_path="pkg://torchbuffet.conf", config_name="config")
    def _main(cfg: DictConfig) -> None:
        run(cfg)

    _main()


if __name__ == "__main__":
    main()
