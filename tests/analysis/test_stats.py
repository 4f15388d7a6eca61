"""Validation statistics: Welch spectra, correlations, coherence, normality, running moments."""

import numpy as np
import pytest
import torch

from torchbuffet.analysis import stats
from torchbuffet.errors import ConfigurationError, ShapeError
from torchbuffet.wind import WindField


def test_given_chunks_when_running_moments_then_equal_numpy_on_concatenated_series():
    rng = np.random.default_rng(0)
    x = 3.0 + rng.normal(size=(1000, 5, 2)) * np.array([1.0, 4.0])
    rm = stats.RunningMoments()
    for a, b in [(0, 1), (1, 37), (37, 500), (500, 1000)]:  # uneven chunks, one of length 1
        rm.update(torch.tensor(x[a:b], dtype=torch.float32) if a == 37 else x[a:b])
    x32 = x.copy()
    x32[37:500] = x[37:500].astype(np.float32)  # that chunk went in as float32
    assert rm.count == 1000
    assert np.allclose(rm.mean.numpy(), x32.mean(0), rtol=1e-12)
    assert np.allclose(rm.std.numpy(), x32.std(0), rtol=1e-10)
    assert np.allclose(rm.rms.numpy(), np.sqrt((x32**2).mean(0)), rtol=1e-12)
    assert np.array_equal(rm.max_abs.numpy(), np.abs(x32).max(0))
    # Chan's merge of two accumulators over consecutive parts gives the same result
    a, b = stats.RunningMoments().update(x[:300]), stats.RunningMoments().update(x[300:])
    a.merge(b)
    assert np.allclose(a.mean.numpy(), x.mean(0)) and np.allclose(a.var.numpy(), x.var(0))
    assert "RunningMoments" in a.summary()
    with pytest.raises(ShapeError):
        a.update(np.zeros((3, 4, 2)))
    with pytest.raises(ConfigurationError):
        _ = stats.RunningMoments().mean


def test_given_large_offset_when_running_moments_then_variance_stays_accurate():
    # Welford/Chan merging avoids the cancellation of E[x²] − E[x]² at a 1e6 offset.
    rng = np.random.default_rng(1)
    x = 1e6 + rng.normal(size=(4096, 3))[:, :, None]
    rm = stats.RunningMoments()
    for s in range(0, 4096, 256):
        rm.update(x[s : s + 256])
    assert np.allclose(rm.var.numpy(), x.var(0), rtol=1e-9)


def test_given_white_noise_when_welch_then_flat_one_sided_density():
    # One-sided PSD of white noise of variance σ² sampled at Δt is 2σ²Δt. Averaged over
    # B = 200 realisations × 15 Hann segments (50 % overlap), the relative SE per bin is
    # ≈ 1/√(B·15·0.95) < 0.02: every bin within 5 SE (10 %); the mean over the 127 inner bins
    # (about 64 independent ones, Hann neighbours are correlated) within 4·0.02/√64 = 1 %.
    rng = np.random.default_rng(2)
    sigma, dt = 1.5, 0.1
    x = sigma * rng.normal(size=(2048, 200, 2))
    est = stats.welch_psd(x, dt, nperseg=256, detrend=False)
    inner = est.psd[1:-1]
    assert np.allclose(inner.mean(0), 2 * sigma**2 * dt, rtol=0.01)
    assert np.all(np.abs(inner / (2 * sigma**2 * dt) - 1) < 0.10)
    assert np.trapezoid(est.psd[:, 0], est.f) == pytest.approx(sigma**2, rel=0.02)


def test_given_series_when_fft_correlation_then_equals_direct_sums():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(50, 3, 4))
    pairs = [(0, 0), (1, 2), (3, 1)]
    est = stats.correlation(x, 6, pairs, dt=0.5)
    for k in range(-6, 7):
        for c, (i, j) in enumerate(pairs):
            if k >= 0:
                direct = (x[k:, :, i] * x[: 50 - k, :, j]).sum(0).mean() / (50 - k)
            else:
                direct = (x[: 50 + k, :, i] * x[-k:, :, j]).sum(0).mean() / (50 + k)
            assert est.correlation[k + 6, c] == pytest.approx(direct, abs=1e-12)
    assert est.lags[0] == -3.0


def test_given_field_when_correlation_target_then_cross_terms_mirror():
    wind = WindField.qingzhou(n_pts=3, deck_length=30.0)
    lags, R = stats.correlation_target(wind, "u", 0.1, 5, [(0, 1), (1, 0), (2, 2)])
    assert lags.shape == (11,) and R.shape == (11, 3)
    assert np.allclose(R[::-1, 0], R[:, 1])  # R_01(−k) = R_10(k)
    assert np.allclose(R[:, 2], R[::-1, 2])  # auto-correlation is even


def test_given_identical_and_independent_series_when_coherence_then_one_and_small():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(1024, 64, 1))
    x = np.concatenate([a, a, rng.normal(size=(1024, 64, 1))], axis=2)
    coh = stats.ensemble_coherence(x, 0.1, [(0, 1), (0, 2)], nperseg=128)
    assert np.allclose(coh.coherence[:, 0], 1.0)
    # Independent: |S_ij| / √(S_ii S_jj) ~ 1/√(number of averages) ≈ 1/√(64·15) ≈ 0.03
    assert coh.coherence[1:-1, 1].mean() < 0.1


def test_given_gaussian_and_uniform_samples_when_normality_then_ks_separates_them():
    rng = np.random.default_rng(5)
    g = stats.normality(rng.normal(size=20000))
    u = stats.normality(rng.uniform(size=20000))
    # KS statistic of an iid normal sample of n = 20000: ~0.87/√n ≈ 0.006 typical, 1.63/√n at
    # the 1 % level (≈ 0.012); a uniform sample sits near 0.06.
    assert g.ks_statistic < 1.63 / np.sqrt(20000) and g.r > 0.999
    assert u.ks_statistic > 0.04
    assert np.all(np.diff(g.ordered) >= 0) and g.theoretical.shape == (20000,)
    with pytest.raises(ConfigurationError):
        stats.normality([1.0, 2.0])


def test_given_bad_series_when_statistics_then_shape_errors():
    with pytest.raises(ShapeError):
        stats.welch_psd(np.zeros(10), 0.1)
    with pytest.raises(ConfigurationError, match="point indices"):
        stats.correlation(np.zeros((10, 1, 2)), 2, [(0, 5)])
    with pytest.raises(ConfigurationError, match="< n_t"):
        stats.correlation(np.zeros((10, 1, 2)), 10, [(0, 1)])


def test_given_chunked_streams_when_streaming_welch_then_equals_scipy_welch_average():
    # Given 3 realisations of 2 series fed in uneven chunks (segments must not straddle the
    # chunk boundaries nor two realisations), when the streaming estimate is formed, then it is
    # scipy.signal.welch's (hann, 50 % overlap, constant detrend) averaged over the realisations,
    # to round-off.
    from scipy import signal as sps

    from torchbuffet.analysis.stats import StreamingWelch

    rng = np.random.default_rng(3)
    n_t, batch, n = 1000, 3, 2
    x = rng.normal(size=(n_t, batch, n)).cumsum(0) * 0.1 + rng.normal(size=(n_t, batch, n))
    sw = StreamingWelch(128, fs=10.0)
    tr = sw.tracker(batch, n)
    for a, b in [(0, 5), (5, 300), (300, 301), (301, 1000)]:
        tr.update(torch.as_tensor(x[a:b]))
    sw.add(tr)
    f, S = sw.result()
    f_ref, S_ref = sps.welch(x, fs=10.0, nperseg=128, axis=0)
    np.testing.assert_allclose(f, f_ref)
    np.testing.assert_allclose(S, S_ref.mean(axis=1), rtol=1e-12, atol=0)
