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

from torchbuffet.plots import wind_validation_figures
from torchbuffet.wind import WindField, WindSimulator

DT = 0.1
POINTS_1BASED = (44, 43, 33)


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

    wind_validation_figures(
        wind, sim, u, w, out, points=[p - 1 for p in POINTS_1BASED], selections=selections
    )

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
