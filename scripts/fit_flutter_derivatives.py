"""Fit the rational-function approximation (Eq. 5.19, ERRATA 8-9) to the Qingzhou flutter
derivatives and report the fits, the thesis's published fit, Theodorsen, the Sears filter and the
modal aerodynamic damping of the Qingzhou first vertical mode.

Usage::

    PYTHONPATH=. python scripts/fit_flutter_derivatives.py --json outputs/flutter_derivatives/report.json
    PYTHONPATH=. python scripts/fit_flutter_derivatives.py --quick --json /tmp/fd.json

Outputs (``--out``, default outputs/flutter_derivatives): the JSON report and the figures
``fig_6_27_<angle>.png`` (Fig. 6.27 analogues: data, this fit, the thesis's printed fit),
``theodorsen_rfa.png`` and ``admittance.png``.

JSON keys
---------
``angles``: per attack angle the fitted parameters, ``min_d`` and the RMS error per derivative
(absolute and relative to the data RMS). ``thesis_published_fit``: the printed coefficients, the
list of what is unphysical about them, and their RMS error against the 0° data.
``theodorsen_max_rel_error``: 2 lags with Roger's apparent-mass term, largest
max|Q_fit - Q|/max|Q| over the pairs for 0.05 <= K <= 2; ``theodorsen_max_rel_error_thesis_form``:
the same without the (iK)² term. ``sears_filter``: parameters and errors of the time-domain
admittance filter. ``qingzhou_damping``: the first vertical mode's aerodynamic damping ratio at 24,
28, 32, 36 and 42 m/s per model, from the Qingzhou ModalModel when
``torchbuffet.structure.bridges.qingzhou.qingzhou_modal_model`` exists (skipped otherwise), and
``section_estimate``: ζ_ae·m̄ [kg/m] of a purely vertical uniform-mass mode at 0.222 Hz (Table 6.3,
case 1), independent of the structural model (divide by the deck mass per length m̄).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

from torchbuffet.aero.buffeting import SearsFilter, admittance
from torchbuffet.aero.flutter_derivatives import (
    TheodorsenFlutterDerivatives,
    qingzhou_flutter_derivatives,
)
from torchbuffet.aero.rational import fit_rational, thesis_published_rfa
from torchbuffet.aero.section import SectionAero
from torchbuffet.aero.self_excited import (
    aerodynamic_damping_ratio,
    build_self_excited,
    frequency_domain_operator,
    modified_rayleigh_damping,
)
from torchbuffet.structure.modal import THESIS_RAYLEIGH, ModalModel

ANGLES = (-3.0, 0.0, 3.0)
SPEEDS = (24.0, 28.0, 32.0, 36.0, 42.0)
DERIVS = ("A1", "A2", "A3", "H1", "H2", "H3")


def _rms_against(source, fd) -> dict:
    """RMS error of ``source``'s derivatives at the table points of ``fd`` (abs and relative)."""
    out = {}
    for n, (v, x) in fd.tables.items():
        keep = v > 0
        f = source.at_reduced_velocity(n, v[keep])
        r = float(np.sqrt(np.mean((f - x[keep]) ** 2)))
        out[n] = {"rms": r, "rms_relative": r / float(np.sqrt(np.mean(x[keep] ** 2)))}
    return out


def published_fit_issues(rfa, U: float = 42.0, B: float = 32.0) -> list[str]:
    """What is unphysical about a fit: lags that do not decay, duplicated terms (ERRATA 8)."""
    issues = []
    for p, t in rfa.terms.items():
        for k, d in enumerate(t.d, start=3):
            if d <= 0:
                rate = -d * U / B
                issues.append(
                    f"{p}: d_{k} = {d:g} <= 0, so exp(-d U t/B) grows at {rate:.3g} 1/s "
                    f"(e-folding time {1 / rate:.3g} s at U = {U:g} m/s) - not a stable memory"
                )
        if t.n_lag == 2 and t.d[0] == t.d[1] and t.C_lag[0] == t.C_lag[1]:
            issues.append(
                f"{p}: the k = 3 and k = 4 terms are identical (C = {t.C_lag[0]:g}, "
                f"d = {t.d[0]:g}): one lag written twice"
            )
    return issues


def fit_angles(n_lags: int) -> dict:
    out = {}
    for a in ANGLES:
        fd = qingzhou_flutter_derivatives(a)
        t0 = time.perf_counter()
        rfa = fit_rational(fd, n_lags=n_lags)
        el = time.perf_counter() - t0
        rms = {
            n: {"rms": t.rms[n], "rms_relative": t.rms_relative[n]}
            for t in rfa.terms.values()
            for n in t.rms
        }
        out[f"{a:+g}"] = {
            "parameters": rfa.to_dict(),
            "min_d": rfa.min_d,
            "rms_per_derivative": rms,
            "fit_seconds": el,
            "_rfa": rfa,
            "_fd": fd,
        }
    return out


def theodorsen_errors(n_K: int) -> dict:
    K = np.geomspace(0.05, 2.0, n_K)
    t = TheodorsenFlutterDerivatives()
    res = {}
    for key, am in (("apparent_mass", True), ("thesis_form", False)):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            rfa = fit_rational(t, K=K, n_lags=2, apparent_mass=am)
        per = {
            p: float(
                np.max(np.abs(rfa.pair_Q(p, K) - t.pair_Q(p, K))) / np.max(np.abs(t.pair_Q(p, K)))
            )
            for p in t.pairs
        }
        res[key] = {
            "max_rel_error": max(per.values()),
            "per_pair": per,
            "parameters": rfa.to_dict(),
            "warnings": [str(w.message) for w in rec],
            "_rfa": rfa,
        }
    return res


def sears_report(quick: bool) -> dict:
    out = {}
    for n in (2, 3) if quick else (2, 3, 4):
        f = SearsFilter.fit(n)
        out[f"{n}_poles"] = {"a": f.a.tolist(), "beta": f.beta.tolist(), "a0": f.a0, **f.error()}
    return out


def _sine_vertical_model(freq_hz: float, length: float = 605.0, n_pts: int = 61) -> ModalModel:
    """One purely vertical sine mode with generalised mass ∫φ² (uniform mass of 1 kg/m)."""
    x = np.linspace(0.0, length, n_pts)
    k = np.pi / length
    shapes = np.zeros((n_pts, 3, 1))
    shapes[:, 1, 0] = np.sin(k * x)
    rot = np.zeros((n_pts, 2, 1))
    rot[:, 0, 0] = -k * np.cos(k * x)
    return ModalModel(
        frequencies=[freq_hz],
        damping_ratios=[0.0],
        shapes=shapes,
        coordinates=np.column_stack([x, 0 * x, 0 * x]),
        rotations=rot,
        generalised_masses=[length / 2],
        mode_types=("vertical",),
    )


def damping_table(modal, section, rfa, fd, mode: int, *, eigen: bool = False) -> dict:
    """ζ_ae of ``mode`` per model and speed: the diagonal estimate -Im Q_nn(ω_n)/(2 m_n ω_n²), and
    with ``eigen`` also the coupled eigenvalue damping of the QS and rational operators."""
    models = {}
    cons = "consistent" if modal.rotations is not None else "lumped"
    for U in SPEEDS:
        ops = {
            "none": build_self_excited("none", modal, section, U),
            f"quasi_steady_{cons}": build_self_excited(
                "quasi_steady", modal, section, U, discretisation=cons
            ),
            "quasi_steady_lumped": build_self_excited(
                "quasi_steady", modal, section, U, discretisation="lumped"
            ),
            "rational": build_self_excited("rational", modal, section, U, rfa=rfa),
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # table read near its ends (clamped)
            ops["tabulated"] = frequency_domain_operator(modal, section, U, fd)
            for name, op in ops.items():
                z = float(aerodynamic_damping_ratio(op, modal, mode)[0])
                models.setdefault(name, []).append(z)
        if eigen:
            for name in (f"quasi_steady_{cons}", "rational"):
                z = float(aerodynamic_damping_ratio(ops[name], modal, mode, method="eigen")[0])
                models.setdefault(f"{name}_eigen", []).append(z)
    return models


def qingzhou_damping(section, rfa, fd) -> dict:
    out: dict = {"speeds_m_s": list(SPEEDS)}
    # structure-free estimate: ζ_ae m̄ for a vertical mode at 0.222 Hz (Table 6.3, case 1)
    sine = _sine_vertical_model(0.222)
    out["section_estimate"] = {
        "note": "zeta_ae * m_bar [kg/m] of a purely vertical uniform-mass mode at 0.222 Hz; "
        "divide by the deck mass per unit length m_bar [kg/m]",
        "zeta_times_mass_per_length_kg_m": damping_table(sine, section, rfa, fd, 0),
    }
    try:
        from torchbuffet.structure.bridges.qingzhou import qingzhou_modal_model
    except ImportError as exc:
        out["available"] = False
        out["note"] = (
            f"torchbuffet.structure.bridges.qingzhou.qingzhou_modal_model is not available "
            f"({exc}); the Qingzhou first-vertical-mode table is skipped"
        )
        print(out["note"])
        return out
    modal = qingzhou_modal_model(case=1, n_modes=30)
    vert = [i for i, t in enumerate(modal.mode_types) if t == "vertical"]
    if vert:
        mode = vert[0]
    else:  # classify by the share of vertical deck motion
        e = np.einsum("i,icn->cn", modal.tributary_lengths, modal.shapes**2)
        e[2] *= (section.B / 2) ** 2
        mode = int(np.argmax(e[1] / e.sum(axis=0) > 0.8))
    out.update(
        available=True,
        mode_index=mode,
        frequency_hz=float(modal.frequencies[mode]),
        zeta_ae=damping_table(modal, section, rfa, fd, mode, eigen=True),
        structural_damping_ratio=float(modal.damping_ratios[mode]),
    )
    if modal.rotations is not None:  # consistent (Matrix27) vs lumped (tributary) operators
        a = build_self_excited("quasi_steady", modal, section, 42.0, discretisation="consistent")
        b = build_self_excited("quasi_steady", modal, section, 42.0, discretisation="lumped")
        firsts = {
            t: modal.mode_types.index(t)
            for t in ("vertical", "lateral", "torsional")
            if t in modal.mode_types
        }
        out["qs_consistent_vs_lumped_at_42"] = {
            "note": "max |consistent - lumped| / max |lumped| over the modal matrices; large "
            "values come from local modes whose shapes the load-point spacing does not resolve",
            "damping_rel_diff": float(
                np.abs(a.damping - b.damping).max() / np.abs(b.damping).max()
            ),
            "stiffness_rel_diff": float(
                np.abs(a.stiffness - b.stiffness).max() / np.abs(b.stiffness).max()
            ),
            "first_modes_diagonal_damping_rel_diff": {
                t: float(abs(a.damping[i, i] - b.damping[i, i]) / abs(b.damping[i, i]))
                for t, i in firsts.items()
            },
        }
    # What the modified Rayleigh damping (5.15) amounts to: it cancels exactly; without it
    # (BETAD on K - K_ae) the extra damping ratio is -β K_ae,nn/(2 m_n ω_n).
    tors = [i for i, t in enumerate(modal.mode_types) if t == "torsional"]
    dz = {}
    for U in SPEEDS:
        op = build_self_excited("quasi_steady", modal, section, U, discretisation="lumped")
        r = modified_rayleigh_damping(op, modal, *THESIS_RAYLEIGH)
        dz.setdefault("first_vertical", []).append(float(r["delta_zeta_uncorrected"][mode]))
        if tors:
            dz.setdefault("first_torsional", []).append(float(r["delta_zeta_uncorrected"][tors[0]]))
    out["rayleigh_uncorrected_delta_zeta"] = dz
    return out


def make_figures(out_dir: Path, angles: dict, theo: dict, quick: bool) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    pub = thesis_published_rfa()
    for key, res in angles.items():
        if quick and key != "+0":
            continue
        fd, rfa = res["_fd"], res["_rfa"]
        fig, axes = plt.subplots(2, 3, figsize=(12, 7), constrained_layout=True)
        for ax, n in zip(axes.ravel(), DERIVS):
            v_hi = fd.tables[n][0].max()
            V = np.linspace(0.3, 1.1 * v_hi, 300)
            rfa.plot(n, ax=ax, V=V, data=fd, color="C0", label="this fit (d > 0)")
            if key == "+0":
                ax.plot(V, pub.at_reduced_velocity(n, V), "C3--", label="thesis fit (as printed)")
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"Qingzhou flutter derivatives at {key} deg (Fig. 6.27 analogue)")
        p = out_dir / f"fig_6_27_{key.replace('+', 'p').replace('-', 'm')}deg.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))
    # Theodorsen fit
    t = TheodorsenFlutterDerivatives()
    K = np.geomspace(0.05, 2.0, 200)
    fig, axes = plt.subplots(2, 4, figsize=(14, 6), constrained_layout=True)
    for j, p in enumerate(t.pairs):
        q = t.pair_Q(p, K)
        for i, part in enumerate(("real", "imag")):
            ax = axes[i, j]
            ax.plot(K, getattr(q, part), "k", lw=2, label="Theodorsen")
            for key, style in (("apparent_mass", "C0--"), ("thesis_form", "C1:")):
                qf = theo[key]["_rfa"].pair_Q(p, K)
                ax.plot(K, getattr(qf, part), style, label=f"2 lags, {key}")
            ax.set_title(f"{'Re' if part == 'real' else 'Im'} Q_{p}")
            ax.set_xscale("log")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    p = out_dir / "theodorsen_rfa.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(str(p))
    # admittance
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    U, B = 30.0, 32.0
    f = np.geomspace(1e-3, 2.0, 300)
    k = np.pi * f * B / U
    for name in ("sears", "liepmann", "davenport"):
        ax.loglog(k, admittance(name).squared(f, U, B), label=name)
    filt = SearsFilter.fit(3)
    ax.loglog(k, np.abs(filt.transfer(k)) ** 2, "k--", label="3-pole Sears filter")
    ax.set_xlabel("k = πfB/U [-]")
    ax.set_ylabel("|χ|² [-]")
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    p = out_dir / "admittance.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(str(p))
    return files


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the report here")
    ap.add_argument("--quick", action="store_true", help="fewer points and figures")
    ap.add_argument("--out", type=Path, default=Path("outputs/flutter_derivatives"))
    ap.add_argument("--n-lags", type=int, default=2)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    section = SectionAero.qingzhou()
    angles = fit_angles(args.n_lags)
    pub = thesis_published_rfa()
    theo = theodorsen_errors(60 if args.quick else 200)
    report = {
        "settings": {"n_lags": args.n_lags, "quick": args.quick, "section": section.summary()},
        "angles": angles,
        "thesis_published_fit": {
            "parameters": pub.to_dict(),
            "unphysical": published_fit_issues(pub),
            "rms_against_0deg_data": _rms_against(pub, angles["+0"]["_fd"]),
        },
        "theodorsen_max_rel_error": theo["apparent_mass"]["max_rel_error"],
        "theodorsen_max_rel_error_thesis_form": theo["thesis_form"]["max_rel_error"],
        "theodorsen": theo,
        "sears_filter": sears_report(args.quick),
        "qingzhou_damping": qingzhou_damping(section, angles["+0"]["_rfa"], angles["+0"]["_fd"]),
    }
    if not args.no_figures:
        args.out.mkdir(parents=True, exist_ok=True)
        report["figures"] = make_figures(args.out, angles, theo, args.quick)
    report["elapsed_seconds"] = time.perf_counter() - t0
    clean = _clean(report)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(clean, indent=2))
    print(
        f"theodorsen_max_rel_error (2 lags + apparent mass): {clean['theodorsen_max_rel_error']:.4f}"
    )
    print(
        f"theodorsen_max_rel_error (2 lags, Eq. 5.19 form): {clean['theodorsen_max_rel_error_thesis_form']:.4f}"
    )
    for k, v in clean["angles"].items():
        print(
            f"{k} deg: min d = {v['min_d']:.4g}; rms rel: "
            + ", ".join(
                f"{n}*={r['rms_relative']:.3f}"
                for n, r in v["rms_per_derivative"].items()
                if r["rms_relative"] is not None
            )
        )
    for s in clean["thesis_published_fit"]["unphysical"]:
        print("published fit:", s)
    return clean


if __name__ == "__main__":
    main()
