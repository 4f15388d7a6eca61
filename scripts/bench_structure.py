"""Benchmark of the Qingzhou structural model: build, prestress, modes, Table 6.3.

Times the three stages the engine needs (issue target: build + prestress + first 50 modes
under 10 s) and compares the sparse shift-invert eigen solve with a dense generalised
eigensolver on the same reduced matrices, measured in the same run (the baseline). Writes the
neutral FE JSON and the case-1 ModalModel next to the JSON report.

Usage::

    PYTHONPATH=. python scripts/bench_structure.py --json outputs/bench_structure.json [--quick]

``--quick`` computes 20 modes and skips the dense baseline (scipy.linalg.eigh of the same
reduced matrices, for the 50 lowest modes).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import scipy

from torchbuffet.structure.bridges import qingzhou as q
from torchbuffet.structure.fe import modal_analysis
from torchbuffet.structure.fe_json import export_fe_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--json", type=Path, required=True, help="output JSON report")
    ap.add_argument("--quick", action="store_true", help="20 modes, no dense baseline")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings (default 3)")
    args = ap.parse_args()
    n_modes = 20 if args.quick else 50
    repeat = 1 if args.quick else max(1, args.repeat)

    build, prestress, modal = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        br = q.qingzhou_fe_model(prestress=False)
        br.model.assemble()
        build.append(time.perf_counter() - t0)
        t1 = time.perf_counter()
        br = q.qingzhou_fe_model()
        prestress.append(br.timings["prestress_seconds"])
        del t1
        t2 = time.perf_counter()
        ms = modal_analysis(br.model, n_modes=n_modes, forces=br.equilibrium.forces)
        modal.append(time.perf_counter() - t2)
    report: dict = {
        "machine": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
        },
        "quick": args.quick,
        "n_modes": n_modes,
        "n_nodes": br.model.n_nodes,
        "n_reduced_dofs": br.model.assemble().n_reduced,
        "build_seconds": min(build),
        "prestress_seconds": min(prestress),
        "modal_seconds": min(modal),
    }
    report["total_seconds"] = (
        report["build_seconds"] + report["prestress_seconds"] + report["modal_seconds"]
    )
    if not args.quick:
        from scipy.linalg import eigh

        a = br.model.assemble()
        K = a.reduce(a.stiffness_full(br.equilibrium.forces)).toarray()
        M = a.reduce(a.M_full).toarray()
        # M is only semi-definite (massless girder-line slopes), so the dense baseline solves
        # M φ = μ K φ for the largest μ = 1/ω² with the positive definite K
        n = K.shape[0]
        t3 = time.perf_counter()
        mu = eigh(M, K, eigvals_only=True, subset_by_index=[n - n_modes, n - 1])
        dense = time.perf_counter() - t3
        lam = np.sort(1.0 / mu)
        report["dense_eigh_seconds"] = dense
        report["modal_speedup_vs_dense"] = dense / report["modal_seconds"]
        report["dense_max_rel_frequency_difference"] = float(
            np.max(np.abs(np.sqrt(lam) / (2 * np.pi) / ms.frequencies - 1))
        )
    eq = br.equilibrium
    report["pretension_residual_max_m"] = eq.max_residual
    report["pretension_residual_rms_m"] = eq.rms_residual
    report["dead_load_deflection_without_pretension_max_m"] = float(
        np.max(np.abs(eq.dead_load_only))
    )
    stress = eq.forces.truss / np.array([t.section.A for t in br.model.trusses])
    report["cable_stress_mpa"] = {
        "min": float(stress.min() / 1e6),
        "max": float(stress.max() / 1e6),
    }
    qm1 = br.modes(1, n_modes=n_modes)
    report["modes"] = [
        {"order": n + 1, "frequency_hz": float(f), "type": t}
        for n, (f, t) in enumerate(zip(qm1.modes.frequencies, qm1.types))
    ]
    table = {}
    for case in (1, 2):
        qm = qm1 if case == 1 else br.modes(2, n_modes=n_modes)
        tc = q.table63_comparison(qm)
        table[f"case{case}"] = [
            {
                "order": r["order"],
                "description": r["description"],
                "thesis_hz": r["thesis_hz"],
                "model_hz": r["model_hz"],
                "model_order": r["model_order"],
                "model_type": r["model_type"],
                "rel_error": r["rel_error"],
                "type_match": r["type_match"],
            }
            for r in tc.rows
        ]
        report[f"table63_case{case}_within_10pct"] = tc.within(0.10)
        report[f"table63_case{case}_within_3pct"] = tc.within(0.03)
    report["table63"] = table
    out_dir = args.json.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    fe_json = export_fe_json(
        br.model,
        out_dir / "qingzhou_fe.json",
        prestress=eq,
        metadata={"case1_prestress": "included"},
    )
    mm = q.qingzhou_modal_model(case=1, n_modes=n_modes, bridge=br)
    npz, _ = mm.save(out_dir / "qingzhou_case1_modal")
    report["fe_json"] = str(fe_json)
    report["modal_model"] = str(npz.with_suffix(""))
    report["parameters"] = {
        k: getattr(br.parameters, k)
        for k in (
            "non_structural_mass",
            "lateral_factor",
            "inertia_factor",
            "warping_fraction",
            "torsion_constant",
            "tower_factor",
        )
    }
    args.json.write_text(json.dumps(report, indent=2))
    print(
        f"build {report['build_seconds']:.3f} s, prestress {report['prestress_seconds']:.3f} s, "
        f"{n_modes} modes {report['modal_seconds']:.3f} s (total {report['total_seconds']:.2f} s)"
    )
    if "dense_eigh_seconds" in report:
        print(
            f"dense eigh baseline {report['dense_eigh_seconds']:.3f} s: sparse shift-invert is "
            f"{report['modal_speedup_vs_dense']:.1f}x faster"
        )
    print(
        f"Table 6.3 within 10 %: case 1 {report['table63_case1_within_10pct']}/14, "
        f"case 2 {report['table63_case2_within_10pct']}/14"
    )
    print(f"report: {args.json}")


if __name__ == "__main__":
    main()
