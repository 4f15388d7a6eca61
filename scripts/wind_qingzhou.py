"""The Qingzhou deck wind field of thesis Section 6.3: Figs. 6.10–6.14 with their targets.

Field: :meth:`WindField.qingzhou <torchbuffet.wind.WindField.qingzhou>` — 87 points evenly over
the 1186.34 m deck at z = 55 m, U = 42 m/s, z0 = 0.01 m, Davenport u (K consistent with the log
law, ERRATA 7) and Lumley–Panofsky w (ERRATA 2); Δt = 0.1 s, 4096 steps (T0 = 409.6 s).

AR orders: chosen for each component by the fidelity criterion (ERRATA 16: auto-spectra within
±10 % and neighbouring-point coherence within ±0.05 over 0.05–1 Hz); the AIC choice (4.14) is
reported next to it. Covariances and targets use the Nyquist convention (ERRATA 15).

Points 33, 43, 44 are 1-based as in the thesis (44 is mid-span, 33 quarter-span).

Outputs in ``--out`` (default outputs/wind_qingzhou):

* fig_6_10_u_series.png   u at points 44, 43, 33 (one realisation);
* fig_6_11_u_psd.png      ensemble Welch PSD of u at 44, 43, 33 with the target S_u(f);
* fig_6_12_correlation.png R_44,44, R_44,33, R_44,43 of u, simulated and target (4.7);
* fig_6_13_w_series.png   w at 44, 43, 33;
* fig_6_14_w_psd.png      PSD of w with the target S_w(f);
* fig_order_selection.png the per-order AIC and fidelity errors of u and w;
* summary.json            orders, fit times, AIC and fidelity tables.

``--quick`` uses fixed low orders (p = 4), 4 realisations of 1024 steps and no order scan.

Usage::

    PYTHONPATH=. python scripts/wind_qingzhou.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from torchbuffet.analysis import stats
from torchbuffet.wind import WindField, WindSimulator

DT = 0.1
POINTS_1BASED = (44, 43, 33)


def _series_figure(t, x, comp: str, title: str, path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, pt in zip(axes, POINTS_1BASED):
        ax.plot(t, x[:, 0, pt - 1], lw=0.6)
        ax.set_ylabel(f"{comp} at {pt} [m/s]")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _psd_figure(wind, x, comp: str, model, title: str, path: Path) -> None:
    est = stats.welch_psd(x, DT, nperseg=1024, detrend=False)
    f_t = np.geomspace(0.003, 0.5 / DT, 300)
    S_t = wind.target_spectrum(comp, f_t, DT)
    S_ar = model.auto_spectrum(f_t)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    for ax, pt in zip(axes, POINTS_1BASED):
        est.plot(pt - 1, ax=ax, label=f"simulated ({est.n_averages} realisations)")
        ax.loglog(f_t, S_ar[:, pt - 1], "C1-", lw=1.0, label=f"S_AR, p = {model.order}")
        ax.loglog(f_t, S_t[:, pt - 1], "k--", lw=1.2, label="target S(f)")
        ax.set_title(f"point {pt}")
        ax.set_ylim(S_t[-1, pt - 1] / 3, S_t[:, pt - 1].max() * 5)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/wind_qingzhou"))
    parser.add_argument("--quick", action="store_true", help="fixed p = 4, small ensemble")
    parser.add_argument("--seed", type=int, default=6)
    parser.add_argument("--batch", type=int, default=None, help="realisations (default 32)")
    parser.add_argument("--p-max", type=int, default=128, help="largest order scanned")
    parser.add_argument("--n-t", type=int, default=None, help="steps (default 4096)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    n_t = args.n_t or (1024 if args.quick else 4096)
    batch = args.batch or (4 if args.quick else 32)

    wind = WindField.qingzhou()
    t0 = time.perf_counter()
    selections = {}
    if args.quick:
        sim = WindSimulator.from_field(wind, DT, order=4)
    else:
        # Full scans (not stopped at the first passing order) so that the AIC table covers
        # 1 … p_max, then the simulator at the fidelity orders.
        selections = {c: wind.select_order(c, DT, p_max=args.p_max) for c in ("u", "w")}
        missing = [c for c, s in selections.items() if s.p_fidelity is None]
        if missing:
            raise SystemExit(f"no order up to --p-max {args.p_max} passes for {missing}")
        sim = WindSimulator.from_field(
            wind, DT, order={c: s.p_fidelity for c, s in selections.items()}
        )
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    u, w = sim.simulate(batch, n_t, seed=args.seed)
    t_sim = time.perf_counter() - t0
    u, w = u.numpy(), w.numpy()
    t = DT * np.arange(n_t)
    mu, mw = sim.generators["u"], sim.generators["w"]

    _series_figure(
        t, u, "u", "Fig. 6.10 analogue: along-wind fluctuations", out / "fig_6_10_u_series.png"
    )
    _psd_figure(
        wind,
        u,
        "u",
        mu,
        "Fig. 6.11 analogue: along-wind PSD (Davenport target)",
        out / "fig_6_11_u_psd.png",
    )
    _series_figure(
        t, w, "w", "Fig. 6.13 analogue: vertical fluctuations", out / "fig_6_13_w_series.png"
    )
    _psd_figure(
        wind,
        w,
        "w",
        mw,
        "Fig. 6.14 analogue: vertical PSD (Lumley–Panofsky target)",
        out / "fig_6_14_w_psd.png",
    )

    pairs = [(43, 43), (43, 32), (43, 42)]  # 0-based: 44–44, 44–33, 44–43
    max_lag = min(400, n_t // 4)
    est = stats.correlation(u, max_lag, pairs, dt=DT)
    lags_t, R_t = stats.correlation_target(wind, "u", DT, max_lag, pairs)
    fig, ax = plt.subplots(figsize=(8, 5))
    labels = ("1: auto 44", "2: cross 44–33", "3: cross 44–43")
    for k, lab in enumerate(labels):
        (line,) = ax.plot(est.lags, est.correlation[:, k], lw=0.9, label=lab)
        ax.plot(lags_t, R_t[:, k], "--", color=line.get_color(), lw=0.9)
    ax.set_xlabel("τ [s]")
    ax.set_ylabel("R [m²/s²]")
    ax.set_title(
        f"Fig. 6.12 analogue: u correlation functions ({batch} realisations; dashed: target (4.7))"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig_6_12_correlation.png", dpi=120)
    plt.close(fig)

    summary: dict = {
        "field": wind.notes,
        "U10_m_s": wind.profile.U10,
        "davenport_K": wind.spectra["u"].K,
        "sigma_u_m_s": float(wind.sigma("u")[0]),
        "sigma_w_m_s": float(wind.sigma("w")[0]),
        "sigma_u_nyquist_m_s": float(wind.sigma("u", dt=DT)[0]),
        "sigma_w_nyquist_m_s": float(wind.sigma("w", dt=DT)[0]),
        "orders": {c: g.order for c, g in sim.generators.items()},
        "build_seconds": t_build,
        "simulate_seconds": t_sim,
        "batch": batch,
        "n_t": n_t,
        "simulated_std_u_at_44": float(u[:, :, 43].std()),
        "simulated_std_w_at_44": float(w[:, :, 43].std()),
        "quick": args.quick,
    }
    if selections:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        for ax, c in zip(axes, ("u", "w")):
            sel = selections[c]
            selections[c].plot(ax=ax)
            ax.set_title(f"{c}: AIC picks p = {sel.p_aic}, fidelity picks p = {sel.p_fidelity}")
        fig.tight_layout()
        fig.savefig(out / "fig_order_selection.png", dpi=120)
        plt.close(fig)
        for c, sel in selections.items():
            summary[f"selection_{c}"] = {
                "p_aic": sel.p_aic,
                "p_fidelity": sel.p_fidelity,
                "aic": sel.aic.tolist(),
                "spectral_error": sel.spectral_error.tolist(),
                "coherence_error": sel.coherence_error.tolist(),
            }
            (out / f"order_table_{c}.txt").write_text(sel.table() + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(sim.summary())
    for c, sel in selections.items():
        print(f"  {c}: {sel.summary()}")
    print(
        f"simulated {batch} × {n_t} steps of u and w in {t_sim:.1f} s (build {t_build:.1f} s); "
        f"σ_u at 44: {summary['simulated_std_u_at_44']:.3f} m/s (target "
        f"{summary['sigma_u_nyquist_m_s']:.3f}), σ_w: {summary['simulated_std_w_at_44']:.3f} "
        f"m/s (target {summary['sigma_w_nyquist_m_s']:.3f}); figures in {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
