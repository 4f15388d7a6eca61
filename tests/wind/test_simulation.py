"""Batched AR streams (4.12)–(4.13), the SRM generator and the u/w simulator."""

import time

import numpy as np
import pytest
import torch

from torchbuffet.errors import ConfigurationError
from torchbuffet.wind import ARModel, SRMGenerator, WindField, WindSimulator, simulate_wind

DT = 0.1


def small_field(n=4, spacing=13.8):
    return WindField.qingzhou(n_pts=n, deck_length=(n - 1) * spacing)


@pytest.fixture(scope="module")
def model():
    return small_field().fit_ar("u", DT, 3)


def ensemble_tolerance(Rt, k, B, z=4.5):
    """z standard errors of the Gaussian ensemble estimate of E[u_a(t+k) u_b(t)] from B samples:
    Var = (R_aa(0) R_bb(0) + R_ab(k)²)/B (Isserlis)."""
    d = np.diag(Rt[0])
    return z * np.sqrt((np.outer(d, d) + Rt[k] ** 2) / B)


def test_given_seed_when_batch_chunk_or_offset_change_then_same_realisations(model):
    # Realisation r depends only on (seed, r): batch 1, 7, 64, any chunk length, any offset.
    # Different GEMM shapes round differently, hence the 1e-12 relative tolerance.
    ref = model.simulate(7, 300, seed=11, chunk_steps=64)
    scale = ref.abs().max()
    for batch, chunk in ((64, 300), (7, 1), (7, 5), (64, 97)):
        other = model.simulate(batch, 300, seed=11, chunk_steps=chunk)
        assert torch.allclose(other[:, :7], ref, rtol=0, atol=1e-12 * scale)
    for r in (0, 3, 6):
        one = model.simulate(1, 300, seed=11, chunk_steps=13, first_realisation=r)
        assert torch.allclose(one[:, 0], ref[:, r], rtol=0, atol=1e-12 * scale)
    shifted = model.simulate(4, 300, seed=11, first_realisation=3)
    assert torch.allclose(shifted, ref[:, 3:], rtol=0, atol=1e-12 * scale)
    # float32 is the same realisation rounded (noise is always drawn in float64)
    f32 = model.simulate(7, 300, seed=11, dtype=torch.float32)
    assert f32.dtype == torch.float32
    assert torch.allclose(f32.double(), ref, rtol=0, atol=1e-4 * scale)
    assert not torch.allclose(model.simulate(7, 300, seed=12), ref)


def test_given_stream_when_chunks_then_shapes_and_lazy(model):
    chunks = list(model.stream(3, 100, seed=0, chunk_steps=32))
    assert [c.shape for c in chunks] == [(32, 3, 4)] * 3 + [(4, 3, 4)]
    # Memory does not grow with the duration: the first chunk of a 10⁹-step stream is immediate.
    t0 = time.perf_counter()
    first = next(iter(model.stream(2, 10**9, seed=0, chunk_steps=16)))
    assert first.shape == (16, 2, 4) and time.perf_counter() - t0 < 2.0


def test_given_stationary_start_when_ensemble_then_target_covariances_from_t0(model):
    # Given B independent realisations, the lag covariances E[u_{t0+k} u_{t0}ᵀ] estimated at
    # t0 = 0 (the drawn start) and t0 = 2 (straddling the start and the recursion) equal R(k).
    B = 6000
    u = model.simulate(B, 8, seed=2).numpy()
    Rt = model.covariances
    for t0 in (0, 2):
        for k in range(4):
            est = np.einsum("bi,bj->ij", u[t0 + k], u[t0]) / B
            assert np.all(np.abs(est - Rt[k]) <= ensemble_tolerance(Rt, k, B))


def test_given_long_run_when_late_time_then_variance_unchanged(model):
    B = 4000
    u = model.simulate(B, 400, seed=3, chunk_steps=128).numpy()
    d = np.diag(model.covariances[0])
    tol = 4.5 * d * np.sqrt(2 / B)  # SE of a Gaussian variance estimate
    assert np.all(np.abs((u[0] ** 2).mean(0) - d) <= tol)
    assert np.all(np.abs((u[-1] ** 2).mean(0) - d) <= tol)


def test_given_simulator_when_u_and_w_then_independent_and_total_speed_added():
    wind = small_field(3)
    sim = WindSimulator.from_field(wind, DT, order=2)
    assert sim.components == ("u", "w")
    u, w = sim.simulate(2000, 4, seed=5)
    assert u.shape == w.shape == (4, 2000, 3)
    # Independent fields: E[u w] = 0 within 4.5 SE (SE = σ_u σ_w / √B).
    su, sw = wind.sigma("u", dt=DT), wind.sigma("w", dt=DT)
    cross = (u[0].numpy()[:, :, None] * w[0].numpy()[:, None, :]).mean(0)
    assert np.all(np.abs(cross) <= 4.5 * np.outer(su, sw) / np.sqrt(2000))
    # (4.13): total=True adds the mean speed to u only
    ut, wt = sim.simulate(2, 4, seed=5, total=True)
    u2, w2 = sim.simulate(2, 4, seed=5)
    assert torch.allclose(ut - u2, torch.tensor(wind.mean_speed).expand_as(ut))
    assert torch.allclose(wt, w2)
    assert "WindSimulator" in sim.summary()
    with pytest.raises(ConfigurationError, match="'fidelity' or 'aic'"):
        WindSimulator.from_field(wind, DT, order="bic")


def test_given_single_indexed_srm_when_factors_then_reproduce_cross_spectrum():
    wind = small_field(3)
    g = SRMGenerator.from_field(wind, "u", DT, 256, indexing="single")
    f = g.frequencies()
    H = g.factors
    assert np.allclose(H @ np.swapaxes(H, 1, 2), wind.cross_spectrum("u", f), rtol=1e-12)
    assert g.triangular


@pytest.mark.parametrize("indexing", ["double", "single"])
def test_given_srm_when_ensemble_then_covariance_of_its_discrete_spectrum(indexing):
    # The SRM's exact covariance is the sum Σ_{m,l} Δf H_jm H_km(f_ml) cos(2π f_ml τ); the ensemble
    # estimate must match it within 4.5 Gaussian standard errors.
    wind = small_field(3)
    g = SRMGenerator.from_field(wind, "u", DT, 256, indexing=indexing)
    B = 3000
    u = g.simulate(B, 256, seed=4).numpy()
    tau = DT * np.array([0, 5])
    if indexing == "single":
        f = g.frequencies()
        H = g.factors  # (N, j, m)
        R = np.einsum("ljm,lkm,tl->tjk", H, H, np.cos(2 * np.pi * np.outer(tau, f))) * g.df
    else:
        f = g.frequencies()  # (m, l)
        H = g.factors  # (m, l, j)
        R = np.einsum("mlj,mlk,tml->tjk", H, H, np.cos(2 * np.pi * tau[:, None, None] * f)) * g.df
    Rfull = np.stack([R[0], R[0], R[0], R[0], R[0], R[1]])  # index k = 5 holds lag 5
    for t0 in (0, 100):
        for i, k in enumerate((0, 5)):
            est = np.einsum("bi,bj->ij", u[t0 + k], u[t0]) / B
            assert np.all(np.abs(est - R[i]) <= ensemble_tolerance(Rfull, k, B))


def srm_variance(g):
    H = g.factors
    spec = "ljm,lkm->jk" if g.indexing == "single" else "mlj,mlk->jk"
    return np.einsum(spec, H, H) * g.df


@pytest.mark.parametrize("indexing", ["double", "single"])
def test_given_srm_when_frequency_step_refined_then_variance_converges_to_target(indexing):
    # The SRM's R(0) is a midpoint-type sum of S over [0, f_N] with step Δf = 1/(MΔt): its error
    # is O(Δf²), so going from M = 1024 to 4096 must cut it by ~16 (at least 10), and at
    # M = 4096 (Section 6.3's length) it is below 1e-3 of the quadrature target (4.7).
    wind = small_field(3)
    target = wind.covariance("u", DT, 0)[0]
    err = [
        np.abs(
            srm_variance(SRMGenerator.from_field(wind, "u", DT, M, indexing=indexing)) / target - 1
        ).max()
        for M in (1024, 4096)
    ]
    assert err[1] < 1e-3 and err[0] / err[1] > 10


def test_given_srm_when_spectrum_then_it_is_the_target_on_the_nyquist_band():
    # The smooth target the SRM lines sample is what frequency-domain references integrate.
    wind = small_field(3)
    g = SRMGenerator.from_field(wind, "u", DT, 256)
    f = np.array([0.0, 0.3, 0.5 / DT])
    np.testing.assert_allclose(g.spectrum(f), wind.cross_spectrum("u", f), rtol=1e-14)
    with pytest.raises(ConfigurationError, match="f_N"):
        g.spectrum([0.6 / DT])


def test_given_srm_when_seeded_then_realisations_independent_of_batch():
    g = SRMGenerator.from_field(small_field(3), "w", DT, 128)
    a = g.simulate(5, 128, seed=9)
    b = g.simulate(2, 128, seed=9, first_realisation=3)
    assert torch.allclose(a[:, 3:], b, atol=1e-12)
    chunks = list(g.stream(5, 128, seed=9, chunk_steps=50))
    assert torch.allclose(torch.cat(chunks), a)
    with pytest.raises(ConfigurationError, match="FFT length"):
        g.simulate(1, 129, seed=0)


def test_given_ar_and_srm_when_same_field_then_same_variance():
    # Cross-check of the two generators: both estimate R(0) of the Nyquist convention.
    wind = small_field(3)
    B, n_t = 400, 1024
    u_ar, _ = simulate_wind(wind, DT, n_t, B, seed=1, order=8)
    u_srm, _ = simulate_wind(wind, DT, n_t, B, seed=1, method="srm", srm_indexing="single")
    target = np.diag(wind.covariance("u", DT, 0)[0])
    for u in (u_ar, u_srm):
        # Per-realisation time variances are correlated in time; use the spread of the B
        # independent realisations as the standard error of their mean.
        v = (u.numpy() ** 2).mean(0)  # (B, n)
        se = v.std(0) / np.sqrt(B)
        # + the SRM's own discretisation error at M = 1024 (< 1 %, see the test above)
        assert np.all(np.abs(v.mean(0) - target) <= 4.5 * se + 0.01 * target)


def test_given_bad_stream_arguments_when_called_then_errors(model):
    with pytest.raises(ConfigurationError):
        next(model.stream(0, 10, seed=0))
    with pytest.raises(ConfigurationError, match=r"torch\.float32 or torch\.float64"):
        next(model.stream(1, 10, seed=0, dtype=torch.float16))
    with pytest.raises(ConfigurationError, match="seed"):
        next(model.stream(1, 10, seed=-1))
    with pytest.raises(ConfigurationError, match="first_realisation"):
        next(model.stream(1, 10, seed=0, first_realisation=1.5))
    assert isinstance(model, ARModel) and "order p = 3" in model.summary()
