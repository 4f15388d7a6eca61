"""Micro-benchmark of the batched Newmark integrator alone (no wind, no load assembly).

For n_modes = 30 modal coordinates with 8 lag-state sets (n_s = 300 states, as for the Qingzhou
case with the rational self-excited model) it measures, at batch 1, 64 and 512, in float32 and
float64 and for both GEMM layouts of the monolithic step:

* steps per second and realisation-steps per second of ``Newmark.run``;
* the time of one GEMM of the same shape as the step's recursion GEMM, measured in the same run,
  and the ratio of the two (``gemm_fraction`` = t_GEMM / t_step: 1 means a step costs exactly its
  one GEMM);
* the achieved flop rate from the documented flop count (``Newmark.flops_per_step``);
* the speed of the thesis's per-step fixed-point scheme, relative to the monolithic step;
* the speed-up over a straightforward per-realisation numpy loop of the same computation (the
  classical Newmark step with the exact lag update, matrices pre-factored), whose result is also
  checked against the integrator's.

Usage::

    PYTHONPATH=. python scripts/bench_newmark.py --json outputs/bench_newmark.json [--quick]
        [--threads N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

from torchbuffet._benchmarking import best_time
from torchbuffet.aero.self_excited import LinearSelfExcited
from torchbuffet.dynamics import Newmark

N_MODES, N_LAG, DT = 30, 8, 0.1


def system(seed: int = 0):
    """A 30-mode bridge-like system (0.1-1.5 Hz, ζ = 0.5-2 %) with a coupled rational operator."""
    rng = np.random.default_rng(seed)
    n = N_MODES
    w = 2 * np.pi * np.linspace(0.1, 1.5, n)
    m = np.eye(n)
    k = np.diag(w**2)
    c = np.diag(2 * np.linspace(0.005, 0.02, n) * w)
    scale = 0.02 * np.outer(w, w) ** 0.5
    op = LinearSelfExcited(
        U=40.0,
        stiffness=scale * rng.normal(size=(n, n)) * 0.1,
        damping=0.002 * rng.normal(size=(n, n)),
        mass=0.001 * rng.normal(size=(n, n)),
        lag_rates=np.geomspace(0.05, 2.0, N_LAG),
        lag_gains=0.002 * rng.normal(size=(N_LAG, n, n)),
        model="rational",
    )
    return m, c, k, op


def warm_best_time(fn, repeats: int) -> float:
    fn()  # warm-up (allocator, BLAS dispatch)
    return best_time(fn, repeats)


def gemm_time(rows: int, cols: int, batch: int, dtype, n_rep: int) -> float:
    """[s] one (rows x cols) @ (cols x batch) GEMM, the step's recursion shape."""
    a = torch.randn(rows, cols, dtype=dtype)
    x = torch.randn(cols, batch, dtype=dtype)
    out = torch.empty(rows, batch, dtype=dtype)

    def loop():
        for _ in range(n_rep):
            torch.mm(a, x, out=out)

    return warm_best_time(loop, 3) / n_rep


def peak_gemm_gflops(dtype) -> float:
    a = torch.randn(512, 512, dtype=dtype)
    b = torch.randn(512, 512, dtype=dtype)
    t = warm_best_time(lambda: torch.mm(a, b), 5)
    return 2 * 512**3 / t / 1e9


def reference_loop(m, c, k, op, forces: np.ndarray) -> np.ndarray:
    """Straightforward per-realisation numpy Newmark (β = ¼, γ = ½) with the exact lag update."""
    n, n_lag = N_MODES, N_LAG
    beta, gamma, dt = 0.25, 0.5, DT
    e = np.exp(-op.lag_rates * dt)
    g = -np.expm1(-op.lag_rates * dt) / (op.lag_rates * dt)
    ms, cs = m - op.mass, c - op.damping
    kl = k - op.stiffness - np.einsum("k,kij->ij", g, op.lag_gains)
    si = np.linalg.inv(ms + gamma * dt * cs + beta * dt**2 * kl)
    hy = np.hstack([e[kk] * op.lag_gains[kk] for kk in range(n_lag)])  # (n, L n)
    hq = -np.einsum("k,kij->ij", g, op.lag_gains)
    a_k = np.hstack(list(op.lag_gains))
    n_t, batch, _ = forces.shape
    out = np.empty((n_t, batch, n))
    for r in range(batch):
        q, v, y = np.zeros(n), np.zeros(n), np.zeros((n_lag, n))
        a = np.linalg.solve(ms, a_k @ y.ravel())  # from rest with zero force
        for j in range(n_t):
            q_t = q + dt * v + dt**2 * (0.5 - beta) * a
            v_t = v + dt * (1 - gamma) * a
            rhs = forces[j, r] - cs @ v_t - kl @ q_t + hy @ y.ravel() + hq @ q
            a_new = si @ rhs
            q_new = q_t + beta * dt**2 * a_new
            v = v_t + gamma * dt * a_new
            y = e[:, None] * y + g[:, None] * (q_new - q)
            q, a = q_new, a_new
            out[j, r] = q
    return out


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--json", type=Path, required=True, help="where to write the results")
    p.add_argument("--quick", action="store_true", help="few steps (a smoke run)")
    p.add_argument(
        "--threads", type=int, default=None, help="torch.set_num_threads (default: keep)"
    )
    args = p.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    repeats = 1 if args.quick else 3
    m, c, k, op = system()
    rng = np.random.default_rng(1)

    # Reference loop: a few realisations, a limited number of steps (it is slow).
    ref_steps, ref_batch = (50, 1) if args.quick else (1000, 2)
    f_ref = rng.normal(size=(ref_steps, ref_batch, N_MODES))
    t0 = time.perf_counter()
    q_ref = reference_loop(m, c, k, op, f_ref)
    ref_rate = ref_steps * ref_batch / (time.perf_counter() - t0)
    nm64 = Newmark(m, c, k, DT, self_excited=op)
    _, tr = nm64.run(torch.tensor(f_ref), nm64.initial_state(ref_batch))
    ref_check = float(np.abs(tr.q.numpy() - q_ref).max() / np.abs(q_ref).max())

    results = []
    fixed_point_rows = []
    peak = {}
    for dtype in (torch.float64, torch.float32):
        name = str(dtype).replace("torch.", "")
        peak[name] = peak_gemm_gflops(dtype)
        integrators = {
            form: Newmark(m, c, k, DT, self_excited=op, form=form, dtype=dtype)
            for form in ("structured", "dense")
        }
        for batch in (1, 64, 512):
            n_steps = 32 if args.quick else (2048 if batch <= 64 else 512)
            forces = torch.randn(n_steps, batch, N_MODES, dtype=dtype)
            for form, nm in integrators.items():
                s0 = nm.initial_state(batch)
                t_run = warm_best_time(lambda nm=nm, s0=s0, f=forces: nm.run(f, s0), repeats)
                t_step = t_run / n_steps
                rows = 2 * N_MODES if form == "structured" else nm.n_state
                t_gemm = gemm_time(rows, nm.n_state, batch, dtype, max(n_steps, 64))
                flops = nm.flops_per_step(form)
                rs = batch / t_step
                results.append(
                    {
                        "dtype": name,
                        "batch": batch,
                        "form": form,
                        "n_steps": n_steps,
                        "steps_per_second": 1 / t_step,
                        "realisation_steps_per_second": rs,
                        "flops_per_step_per_realisation": flops,
                        "achieved_gflops": flops * batch / t_step / 1e9,
                        "gemm_shape": [rows, nm.n_state, batch],
                        "gemm_seconds": t_gemm,
                        "gemm_gflops": 2 * rows * nm.n_state * batch / t_gemm / 1e9,
                        "step_seconds": t_step,
                        "gemm_fraction": t_gemm / t_step,
                        "speedup_vs_reference_loop": rs / ref_rate,
                    }
                )
                r = results[-1]
                print(
                    f"{name:8s} batch {batch:4d} {form:10s} {r['steps_per_second']:10.0f} steps/s "
                    f"{rs:12.0f} real.-steps/s  {r['achieved_gflops']:6.2f} GF/s  "
                    f"GEMM fraction {r['gemm_fraction']:.2f}  x{r['speedup_vs_reference_loop']:.0f} "
                    "vs numpy loop"
                )
            # The thesis's per-step fixed-point iteration (Section 5.3.3), for comparison.
            fp = Newmark(m, c, k, DT, self_excited=op, scheme="fixed_point", dtype=dtype)
            n_fp = 8 if args.quick else 64
            s0 = fp.initial_state(batch)
            t_fp = (
                warm_best_time(lambda fp=fp, s0=s0, f=forces[:n_fp]: fp.run(f, s0), repeats) / n_fp
            )
            mono = next(
                r
                for r in results
                if r["dtype"] == name and r["batch"] == batch and r["form"] == "structured"
            )
            fixed_point_rows.append(
                {
                    "dtype": name,
                    "batch": batch,
                    "n_steps": n_fp,
                    "steps_per_second": 1 / t_fp,
                    "realisation_steps_per_second": batch / t_fp,
                    "monolithic_speedup": mono["steps_per_second"] * t_fp,
                }
            )
            print(
                f"{name:8s} batch {batch:4d} fixed-point {1 / t_fp:9.0f} steps/s "
                f"(monolithic structured is x{mono['steps_per_second'] * t_fp:.0f} faster)"
            )
    report = {
        "benchmark": "bench_newmark",
        "quick": args.quick,
        "system": {"n_modes": N_MODES, "n_lag": N_LAG, "n_state": nm64.n_state, "dt_s": DT},
        "machine": {
            "torch": torch.__version__,
            "numpy": np.__version__,
            "threads": torch.get_num_threads(),
            "processor": platform.processor() or platform.machine(),
        },
        "peak_gemm_gflops_512": peak,
        "reference_loop": {
            "realisation_steps_per_second": ref_rate,
            "steps": ref_steps,
            "realisations": ref_batch,
            "max_relative_difference_to_integrator": ref_check,
        },
        "results": results,
        "fixed_point_scheme": fixed_point_rows,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2))
    print(
        f"reference numpy loop: {ref_rate:.0f} realisation-steps/s "
        f"(max rel. difference to the integrator {ref_check:.1e}); wrote {args.json}"
    )
    return report


if __name__ == "__main__":
    main()
