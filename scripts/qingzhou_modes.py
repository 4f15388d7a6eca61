"""The Qingzhou bridge model: deck derivation, calibration, initial equilibrium, Table 6.3.

Prints the equivalent spine-section derivation, the calibrated parameters, the dead-load
equilibrium (pretension residual and cable stresses), the classified modes and the Table 6.3
comparison for case 1 (K + K_G, with cable pretension) and case 2 (K), and writes mode-shape
plots to ``outputs/qingzhou/``.

Usage::

    PYTHONPATH=. python scripts/qingzhou_modes.py [--n-modes 50] [--out outputs/qingzhou]
    PYTHONPATH=. python scripts/qingzhou_modes.py --calibrate   # rerun the calibration

``--calibrate`` reruns :func:`calibrate_qingzhou` from the uncalibrated values and prints the
``CALIBRATED`` constants to paste into ``torchbuffet/structure/bridges/qingzhou.py``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from torchbuffet.structure.bridges import qingzhou as q


def _cable_table(br: q.QingzhouBridge) -> str:
    eq = br.equilibrium
    N = eq.forces.truss
    A = np.array([t.section.A for t in br.model.trusses])
    lines = [
        "cable forces at the dead-load equilibrium, tower 1, windward plane:",
        f"{'cable':<8}{'group':>6}{'N0 [MN]':>9}{'N [MN]':>9}{'sigma [MPa]':>12}",
    ]
    for k, name in enumerate(br.cable_names):
        if name.startswith("T1-") and name.endswith("-W"):
            lines.append(
                f"{name[3:-2]:<8}{br.cable_group[k]:>6}{eq.pretensions[k] / 1e6:>9.3f}"
                f"{N[k] / 1e6:>9.3f}{N[k] / A[k] / 1e6:>12.0f}"
            )
    s = N / A / 1e6
    lines.append(
        f"all stays: sigma {s.min():.0f}–{s.max():.0f} MPa "
        f"({100 * s.max() / 1860:.0f} % of the 1860 MPa strength)"
    )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--n-modes", type=int, default=50)
    ap.add_argument("--out", type=Path, default=Path("outputs/qingzhou"))
    ap.add_argument("--calibrate", action="store_true", help="rerun the calibration")
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args()

    params = q.CALIBRATED
    if args.calibrate:
        res = q.calibrate_qingzhou()
        print(res.summary())
        p = res.parameters
        print("\nCALIBRATED = QingzhouParameters(")
        for name in ("non_structural_mass", "lateral_factor", "inertia_factor", "tower_factor"):
            print(f"    {name}={getattr(p, name)!r},")
        print(f"    provenance={p.provenance!r},\n)")
        params = p
    print(q.derive_deck_section(params).summary())
    print(f"\nparameters: {params}\n")
    br = q.qingzhou_fe_model(parameters=params)
    m = br.model
    print(
        f"model: {m.n_nodes} nodes, {m.n_beams} beams, {m.n_trusses} stays, "
        f"{m.assemble().n_reduced} independent DOFs, total mass {m.total_mass() / 1e3:.0f} t"
    )
    print(br.equilibrium.summary())
    print(_cable_table(br))
    results = {}
    for case in (1, 2):
        qm = br.modes(case, n_modes=args.n_modes)
        results[case] = qm
        print()
        print(qm.summary())
        print()
        print(q.table63_comparison(qm).summary())
    if args.no_plots:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from torchbuffet.structure.plotting import plot_model

    args.out.mkdir(parents=True, exist_ok=True)
    mm = q.qingzhou_modal_model(case=1, n_modes=args.n_modes, bridge=br)
    axes = mm.plot_shapes(range(8))
    axes[0].figure.tight_layout()
    axes[0].figure.savefig(args.out / "deck_modes_case1.png", dpi=120)
    plt.close(axes[0].figure)
    qm = results[1]
    fig, axs = plt.subplots(3, 1, figsize=(12, 10))
    plot_model(m, ax=axs[0], view="xz")
    plot_model(m, qm.modes, 0, ax=axs[1], view="xz")
    plot_model(m, qm.modes, qm.first("lateral"), ax=axs[2], view="xy")
    fig.tight_layout()
    fig.savefig(args.out / "elevation_modes_case1.png", dpi=120)
    plt.close(fig)
    fig, axs = plt.subplots(1, 2, figsize=(10, 6))
    plot_model(m, qm.modes, qm.first("tower"), ax=axs[0], view="yz")
    plot_model(m, qm.modes, qm.first("torsional"), ax=axs[1], view="yz")
    fig.tight_layout()
    fig.savefig(args.out / "cross_section_modes_case1.png", dpi=120)
    plt.close(fig)
    print(f"\nplots written to {args.out}/")


if __name__ == "__main__":
    main()
