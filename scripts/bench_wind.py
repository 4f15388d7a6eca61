"""Benchmark of the wind engine on the Qingzhou field (87 points, u and w, Δt = 0.1 s, 4096 steps).

Measured in one run, so that only ratios matter across machines:

``fit_seconds``
    Covariance (4.7) + Yule–Walker fit (Whittle) + stationary-start factors + companion
    spectral radius, for p = 4 and for the fidelity-selected order of each component; the keys
    ``p4`` and ``p_fidelity`` are the u + w totals, ``p_fidelity_order`` the orders, and
    ``by_component`` the split. ``order_selection_seconds`` is the scan that picks the orders.
``realisations_per_second``
    AR streams of u and w together (:class:`~torchbuffet.wind.WindSimulator`, fidelity orders),
    4096-step realisations per second at batch 1, 64, 1024 in float32 and float64, the stream
    consumed chunk by chunk (nothing stored). ``realisations_per_second_p4`` is the same at p = 4
    (with ``machine_bound_realisations_per_second_p4`` and ``efficiency_p4``). Batches above 64
    run in a fresh process (``--worker``), whose peak memory is ``peak_rss_mb``.
``machine_bound_realisations_per_second``
    This machine's ceiling for the same work: batch / max(t_normals, t_flops) with t_normals =
    the normals of a run at the measured :func:`torch.randn` rate of the same dtype and chunk
    shape, and t_flops = the recursion's FLOPs (2·batch·p·n² per step for Σ Ψ_k u_{t−k} plus
    2·batch·n² for L_N n_t) at the GEMM rates measured for the same shapes. ``efficiency`` is
    measured / bound.
``srm_realisations_per_second``
    The same u + w field by the spectral representation method (double- and single-indexed).
``numpy_loop_realisations_per_second``
    A straightforward per-realisation numpy AR loop (one matrix–vector product per lag per step,
    as the thesis's MATLAB code does), at the same orders.
``peak_rss_mb``
    Peak resident memory of the process (:func:`resource.getrusage`).

Usage::

    PYTHONPATH=. python scripts/bench_wind.py --json outputs/bench_wind.json [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from torchbuffet._benchmarking import best_time, peak_rss_mb, run_worker
from torchbuffet.wind import ARModel, SRMGenerator, WindField, WindSimulator

DT = 0.1
N_T = 4096
# FLOPs per timed GEMM-rate loop; --quick lowers it (the quick mode only checks the keys).
GEMM_FLOPS = 2e8


def _fit(wind: WindField, comp: str, p: int) -> tuple[ARModel, float]:
    t0 = time.perf_counter()
    R = wind.covariance(comp, DT, p)
    model = ARModel.fit(R, DT, component=comp, convention="nyquist")
    return model, time.perf_counter() - t0


def _consume(sim: WindSimulator, batch: int, n_t: int, dtype, chunk: int) -> float:
    t0 = time.perf_counter()
    for _chunks in sim.stream(batch, n_t, seed=1, dtype=dtype, chunk_steps=chunk):
        pass
    return time.perf_counter() - t0


def _randn_rate(shape, dtype, repeats: int) -> float:
    x = torch.empty(shape, dtype=dtype)
    x.normal_()
    t = best_time(lambda: x.normal_(), repeats)
    return x.numel() / t


def _gemm_rate(batch: int, k: int, n: int, dtype, repeats: int) -> float:
    A = torch.randn(batch, k, dtype=dtype)
    W = torch.randn(k, n, dtype=dtype) * 1e-3
    C = torch.zeros(batch, n, dtype=dtype)
    reps = max(3, int(GEMM_FLOPS / (2 * batch * k * n)))

    def run():
        for _ in range(reps):
            C.addmm_(A, W)

    run()
    return reps * 2 * batch * k * n / best_time(run, repeats)


def machine_bound(orders: dict, n: int, batch: int, n_t: int, dtype, chunk: int, repeats: int):
    """Realisations per second allowed by the normal draws or by the GEMM FLOPs, whichever is
    slower, for u and w at ``orders``."""
    normals = len(orders) * batch * n_t * n
    t_normals = normals / _randn_rate((chunk, batch, n), dtype, repeats)
    t_flops = 0.0
    for p in orders.values():
        t_flops += n_t * 2 * batch * p * n * n / _gemm_rate(batch, p * n, n, dtype, repeats)
        t_flops += n_t * 2 * batch * n * n / _gemm_rate(batch * chunk, n, n, dtype, repeats)
    return batch / max(t_normals, t_flops), {"t_normals": t_normals, "t_flops": t_flops}


def numpy_loop(models: dict, n_t: int, seed: int = 0) -> float:
    """Seconds for one realisation of every component by a per-step, per-lag numpy loop."""
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    for m in models.values():
        p, n = m.order, m.n_pts
        psi, L = np.asarray(m.psi), np.asarray(m.L_N)
        u = np.zeros((n_t, n))
        for t in range(n_t):
            acc = L @ rng.standard_normal(n)
            for k in range(min(p, t)):
                acc += psi[k] @ u[t - 1 - k]
            u[t] = acc
    return time.perf_counter() - t0


def _worker(orders: dict, batches: list[int], n_t: int, chunk: int) -> dict:
    """Fit u and w and time the large-batch streams; run in its own process (``--worker``)."""
    wind = WindField.qingzhou()
    sims = {}
    for label, ords in (("fidelity", orders), ("p4", {"u": 4, "w": 4})):
        gens = {c: _fit(wind, c, p)[0] for c, p in ords.items()}
        sims[label] = WindSimulator(generators=gens, mean_speed=wind.mean_speed, dt=DT)
    res: dict = {}
    for dtype, name in ((torch.float32, "float32"), (torch.float64, "float64")):
        res[name] = {}
        for b in batches:
            res[name][str(b)] = {k: _consume(s, b, n_t, dtype, chunk) for k, s in sims.items()}
    res["peak_rss_mb"] = peak_rss_mb()
    return res


def _run_worker(orders: dict, batches: list[int], n_t: int, chunk: int) -> dict:
    spec = json.dumps({"orders": orders, "batches": batches, "n_t": n_t, "chunk": chunk})
    return run_worker(__file__, spec)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("outputs/bench_wind.json"))
    parser.add_argument("--quick", action="store_true", help="small orders, batches and runs")
    parser.add_argument("--p-max", type=int, default=128)
    parser.add_argument("--n-t", type=int, default=None, help="steps per realisation")
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        spec = json.loads(args.worker)
        print(json.dumps(_worker(spec["orders"], spec["batches"], spec["n_t"], spec["chunk"])))
        return 0
    quick = args.quick
    global GEMM_FLOPS
    if quick:
        GEMM_FLOPS = 2e6
    repeats = 1 if quick else 3
    n_t = args.n_t or (128 if quick else N_T)
    batches = (1, 8, 128) if quick else (1, 64, 1024)
    p_max = 4 if quick else args.p_max
    chunk = 32
    sections: dict = {}
    clock = time.perf_counter()

    wind = WindField.qingzhou()
    n = wind.n_pts
    out: dict = {
        "machine": {
            "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "torch": torch.__version__,
            "load_average_start": os.getloadavg(),
        },
        "n_pts": n,
        "n_t": n_t,
        "quick": quick,
    }

    # ---- order selection and fits
    t0 = time.perf_counter()
    sels = {c: wind.select_order(c, DT, p_max=p_max) for c in ("u", "w")}
    out["order_selection_seconds"] = time.perf_counter() - t0
    sections["order_selection"] = time.perf_counter() - clock
    orders = {}
    for c, sel in sels.items():
        orders[c] = sel.p_fidelity if sel.p_fidelity is not None else p_max
    out["p_aic"] = {c: s.p_aic for c, s in sels.items()}
    out["fidelity_reached"] = {c: s.p_fidelity is not None for c, s in sels.items()}

    fits: dict = {"u": {}, "w": {}}
    models_p4, models_fid = {}, {}
    for c in ("u", "w"):
        _fit(wind, c, 4)  # warm-up (first-call costs)
        times = []
        for _ in range(repeats):
            models_p4[c], t = _fit(wind, c, 4)
            times.append(t)
        fits[c]["p4"] = min(times)
        times = []
        for _ in range(repeats):
            models_fid[c], t = _fit(wind, c, orders[c])
            times.append(t)
        fits[c]["p_fidelity"] = min(times)
    out["fit_seconds"] = {
        "p4": fits["u"]["p4"] + fits["w"]["p4"],
        "p_fidelity": fits["u"]["p_fidelity"] + fits["w"]["p_fidelity"],
        "p_fidelity_order": orders,
        "by_component": fits,
    }

    sections["fits"] = time.perf_counter() - clock - sum(sections.values())
    sim_fid = WindSimulator(generators=models_fid, mean_speed=wind.mean_speed, dt=DT)
    sim_p4 = WindSimulator(generators=models_p4, mean_speed=wind.mean_speed, dt=DT)

    # ---- AR streams and machine bound
    rates: dict = {}
    rates_p4: dict = {}
    bounds: dict = {}
    detail: dict = {}
    bounds_p4: dict = {}
    detail_p4: dict = {}
    big = [b for b in batches if b > 64]
    worker = _run_worker(orders, big, n_t, chunk) if big else {}
    for dtype, name in ((torch.float32, "float32"), (torch.float64, "float64")):
        rates[name], rates_p4[name], bounds[name], detail[name] = {}, {}, {}, {}
        bounds_p4[name], detail_p4[name] = {}, {}
        for b in batches:
            if b in big:  # measured in a fresh process, which also gives the streaming peak RSS
                t, t4 = worker[name][str(b)]["fidelity"], worker[name][str(b)]["p4"]
            else:
                _consume(sim_fid, b, min(n_t, 2 * chunk), dtype, chunk)  # warm-up
                t = min(_consume(sim_fid, b, n_t, dtype, chunk) for _ in range(repeats))
                t4 = min(_consume(sim_p4, b, n_t, dtype, chunk) for _ in range(repeats))
            rates[name][str(b)] = b / t
            rates_p4[name][str(b)] = b / t4
            bound, parts = machine_bound(orders, n, b, n_t, dtype, chunk, repeats)
            bounds[name][str(b)] = bound
            detail[name][str(b)] = {**parts, "efficiency": (b / t) / bound, "seconds": t}
            bound4, parts4 = machine_bound({"u": 4, "w": 4}, n, b, n_t, dtype, chunk, repeats)
            bounds_p4[name][str(b)] = bound4
            detail_p4[name][str(b)] = {**parts4, "efficiency": (b / t4) / bound4, "seconds": t4}
    out["realisations_per_second"] = rates
    out["realisations_per_second_p4"] = rates_p4
    out["machine_bound_realisations_per_second"] = bounds
    out["machine_bound_detail"] = detail
    out["efficiency"] = {d: {b: v["efficiency"] for b, v in detail[d].items()} for d in detail}
    out["machine_bound_realisations_per_second_p4"] = bounds_p4
    out["efficiency_p4"] = {
        d: {b: v["efficiency"] for b, v in detail_p4[d].items()} for d in detail_p4
    }

    sections["ar_streams"] = time.perf_counter() - clock - sum(sections.values())

    # ---- SRM baseline (float64), both indexings
    srm: dict = {}
    b_srm = 1 if quick else 8
    for indexing in ("double", "single"):
        t0 = time.perf_counter()
        gens = {c: SRMGenerator.from_field(wind, c, DT, n_t, indexing=indexing) for c in "uw"}
        t_build = time.perf_counter() - t0
        t = best_time(lambda gens=gens: [g.simulate(b_srm, n_t, seed=1) for g in gens.values()], 1)
        srm[indexing] = {
            "realisations_per_second": b_srm / t,
            "build_seconds": t_build,
            "batch": b_srm,
        }
    out["srm_realisations_per_second"] = srm["double"]["realisations_per_second"]
    out["srm_detail"] = srm

    sections["srm"] = time.perf_counter() - clock - sum(sections.values())

    # ---- numpy per-realisation loop
    n_np = 1 if quick else 2
    t_np = sum(numpy_loop(models_fid, n_t, seed=s) for s in range(n_np))
    out["numpy_loop_realisations_per_second"] = n_np / t_np

    sections["numpy_loop"] = time.perf_counter() - clock - sum(sections.values())
    out["section_seconds"] = sections
    process_peak = peak_rss_mb()
    out["peak_rss_mb"] = worker.get("peak_rss_mb", process_peak)
    out["peak_rss_mb_note"] = (
        f"peak of a fresh process that fits u and w and streams batch {big[0]} in float32 and "
        "float64"
        if big
        else "peak of this process (no large batch in this run)"
    )
    out["peak_rss_mb_bench_process"] = process_peak
    out["machine"]["load_average_end"] = os.getloadavg()
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    print(
        json.dumps(
            {
                k: out[k]
                for k in (
                    "fit_seconds",
                    "realisations_per_second",
                    "machine_bound_realisations_per_second",
                    "efficiency",
                    "srm_realisations_per_second",
                    "numpy_loop_realisations_per_second",
                    "peak_rss_mb",
                )
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
