"""The four-point AR example of thesis Section 4.3: Figs. 4.3–4.6, Table 4.1 and S_AR for p = 1…32.

Setup (Section 4.3): Davenport along-wind spectrum (3.16) with v10 = 25 m/s over z0 = 0.4 m,
Δt = 0.1 s, Davenport coherence (4.9) with (Cx, Cy, Cz) = (8, 16, 10). Davenport's K is the value
consistent with the log law, K = (κ/ln(10/z0))² = 0.0154 (the text gives no K for this example).
The mean speeds follow the log law through U(10 m) = 25 m/s.

Fig. 4.2's coordinates are not in the text. The points chosen here show what Figs. 4.3–4.5 show
(near and far points at one height, and a point at another height):

    A = (0, 0, 40) m          reference
    B = (20, 0, 40) m         near A, same height
    C = (60, 0, 40) m         far from A, same height
    D = (20, 0, 20) m         20 m below B, a different height (and mean speed)

Outputs (PNG and JSON) go to ``--out`` (default outputs/wind_four_point):

* fig_4_3_series.png      one realisation at A–D (AR(4), as in the thesis);
* fig_4_4_psd.png         ensemble Welch PSD at A–D for AR(4) and the fidelity-selected order,
                          with the target S(f) (Nyquist convention, ERRATA 15);
* fig_4_5_correlation.png R_AA, R_AB, R_AC, R_AD simulated and target (4.7);
* fig_4_6_normal.png      normal probability plot at A with the KS statistic;
* fig_sar_orders.png      S_AR(f) of p = 1…32 at A against the target;
* table_4_1.txt / summary.json.

Table 4.1: the thesis's AIC values cannot be reproduced as printed. With σ² the largest
eigenvalue of R_N, σ² cannot increase with p (R_N decreases in the Loewner order as the order
grows), so AIC(p + 1) − AIC(p) <= 2/N; the printed step from p = 4 to p = 5 is +0.0586, which
needs N <= 34 samples — far from any series length of the example. The absolute level also
depends on the unstated K, N and point layout. Ours are printed next to the thesis's.

Usage::

    PYTHONPATH=. python scripts/wind_four_point.py [--quick] [--out DIR]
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
from torchbuffet.wind import LogProfile, WindField

#: Table 4.1 of the thesis, AIC for p = 1 … 5.
THESIS_AIC = (1.9032, 1.6241, 1.5722, 1.5903, 1.6489)

POINTS = np.array([[0.0, 0.0, 40.0], [20.0, 0.0, 40.0], [60.0, 0.0, 40.0], [20.0, 0.0, 20.0]])
NAMES = ("A", "B", "C", "D")
DT = 0.1


def build_field() -> WindField:
    """The four-point field of Section 4.3 (see the module docstring)."""
    profile = LogProfile(z0=0.4, U_ref=25.0, z_ref=10.0)
    return WindField.from_points(
        POINTS,
        profile=profile,
        name="Section 4.3 four-point example",
        notes="Davenport, v10 = 25 m/s, z0 = 0.4 m, K consistent with the log law",
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("outputs/wind_four_point"))
    parser.add_argument("--quick", action="store_true", help="small orders and ensemble")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--p-max", type=int, default=None, help="largest order (default 32)")
    parser.add_argument("--n-t", type=int, default=None, help="steps (default 4096)")
    parser.add_argument("--batch", type=int, default=None, help="realisations (default 64)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    p_max = args.p_max or (12 if args.quick else 32)
    n_t = args.n_t or (1024 if args.quick else 4096)
    batch = args.batch or (8 if args.quick else 64)
    if p_max < 5:
        raise SystemExit("--p-max must be >= 5 to tabulate Table 4.1")
    wind = build_field()

    t0 = time.perf_counter()
    sel = wind.select_order("u", DT, p_max=p_max, n_samples=n_t)
    t_sel = time.perf_counter() - t0
    p_fid = sel.p_fidelity
    orders = sorted({4, p_fid or p_max})
    models = {p: wind.fit_ar("u", DT, p) for p in orders}

    # ---- Table 4.1
    lines = [
        f"Table 4.1 analogue: AIC(p) = ln λ_max(R_N) + 2p/N  (N = {n_t}, σ² in m²/s²)",
        f"{'p':>3} {'AIC (ours)':>11} {'AIC (thesis)':>13}",
    ]
    for p in range(1, 6):
        lines.append(f"{p:3d} {sel.aic[p - 1]:11.4f} {THESIS_AIC[p - 1]:13.4f}")
    lines.append(
        f"AIC picks p = {sel.p_aic} over 1…{p_max} (thesis: 3 of 1…5); fidelity picks p = {p_fid}"
    )
    lines.append(
        "The printed AIC rises by 0.0586 from p = 4 to 5, but AIC(p+1) − AIC(p) <= 2/N when σ² "
        "is λ_max(R_N) (R_N decreases with p); this needs N <= 34, so the printed values "
        "cannot come from (4.14) with an exact Yule–Walker fit."
    )
    table = "\n".join(lines)
    (out / "table_4_1.txt").write_text(table + "\n\n" + sel.table() + "\n")

    # ---- simulations
    sims = {p: m.simulate(batch, n_t, seed=args.seed).numpy() for p, m in models.items()}
    u4 = sims[4]
    t = DT * np.arange(n_t)

    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(t, u4[:, 0, i], lw=0.6)
        ax.set_ylabel(f"u at {NAMES[i]} [m/s]")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Fig. 4.3 analogue: AR(4) fluctuations, one realisation")
    fig.tight_layout()
    fig.savefig(out / "fig_4_3_series.png", dpi=120)
    plt.close(fig)

    f_t = np.geomspace(0.005, 0.5 / DT, 300)
    S_t = wind.target_spectrum("u", f_t, DT)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    for i, ax in enumerate(axes.ravel()):
        for p, u in sims.items():
            est = stats.welch_psd(u, DT, nperseg=2048, detrend=False)
            est.plot(i, ax=ax, label=f"simulated AR({p})")
        ax.loglog(f_t, S_t[:, i], "k--", label="target S(f)")
        ax.set_title(f"node {NAMES[i]}")
        ax.set_ylim(S_t[-1, i] / 3, S_t[:, i].max() * 5)
        ax.legend(fontsize=7)
    fig.suptitle(f"Fig. 4.4 analogue: PSD, ensemble of {batch} × {n_t} steps")
    fig.tight_layout()
    fig.savefig(out / "fig_4_4_psd.png", dpi=120)
    plt.close(fig)

    max_lag = min(300, n_t // 4)
    pairs = [(0, 0), (0, 1), (0, 2), (0, 3)]
    lags_t, R_t = stats.correlation_target(wind, "u", DT, max_lag, pairs)
    fig, ax = plt.subplots(figsize=(8, 5))
    p_show = p_fid or 4
    est = stats.correlation(sims[p_show], max_lag, pairs, dt=DT)
    for k, (i, j) in enumerate(pairs):
        (line,) = ax.plot(
            est.lags,
            est.correlation[:, k],
            lw=0.9,
            label=f"{k + 1}: R_{NAMES[i]}{NAMES[j]} AR({p_show})",
        )
        ax.plot(lags_t, R_t[:, k], "--", color=line.get_color(), lw=0.9)
    ax.set_xlabel("τ [s]")
    ax.set_ylabel("R [m²/s²]")
    ax.set_title("Fig. 4.5 analogue: correlation functions (dashed: target (4.7))")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig_4_5_correlation.png", dpi=120)
    plt.close(fig)

    norm = stats.normality(u4[:, :, 0])
    fig, ax = plt.subplots(figsize=(6, 6))
    norm.plot(ax=ax)
    ax.set_title(f"Fig. 4.6 analogue: node A, KS statistic {norm.ks_statistic:.4f}")
    fig.tight_layout()
    fig.savefig(out / "fig_4_6_normal.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 6))
    R_all = wind.covariance("u", DT, p_max)
    from torchbuffet.wind import ARModel

    cmap = plt.get_cmap("viridis")
    for p in range(1, p_max + 1):
        m = ARModel.fit(R_all[: p + 1], DT, check_stability=False)
        ax.loglog(f_t, m.auto_spectrum(f_t)[:, 0], color=cmap(p / p_max), lw=0.8)
    ax.loglog(f_t, S_t[:, 0], "k--", lw=2, label="target S(f)")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(1, p_max))
    fig.colorbar(sm, ax=ax, label="AR order p")
    ax.axvspan(*sel.band, color="0.9", zorder=0, label="fidelity band")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel("S_AR at A [m²/s²/Hz]")
    ax.set_title(f"S_AR(f) for p = 1…{p_max} against the target")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig_sar_orders.png", dpi=120)
    plt.close(fig)

    f_band = np.geomspace(*sel.band, 50)
    ratio = {
        p: (models[p].auto_spectrum(f_band) / wind.target_spectrum("u", f_band, DT)).tolist()
        for p in orders
    }
    summary = {
        "points_m": POINTS.tolist(),
        "mean_speed_m_s": wind.mean_speed.tolist(),
        "davenport_K": wind.spectra["u"].K,
        "p_aic": sel.p_aic,
        "p_fidelity": p_fid,
        "aic": dict(zip(map(int, sel.orders), map(float, sel.aic))),
        "thesis_aic": dict(zip(range(1, 6), THESIS_AIC)),
        "spectral_error": dict(zip(map(int, sel.orders), map(float, sel.spectral_error))),
        "selection_seconds": t_sel,
        "band_ratio_S_AR_over_S_at_A": {p: [r[0] for r in ratio[p]] for p in orders},
        "ks_statistic_A": norm.ks_statistic,
        "quick": args.quick,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(table)
    print(sel.summary())
    print(f"normality at A: KS statistic {norm.ks_statistic:.4f}; figures in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
