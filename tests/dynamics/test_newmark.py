"""Newmark with coupled matrices and lag states: frequency domain, schemes, precision, streaming."""

import itertools
import math

import numpy as np
import pytest
import torch

from torchbuffet.aero.self_excited import LinearSelfExcited
from torchbuffet.dynamics import Newmark, NewmarkState
from torchbuffet.errors import (
    AeroelasticInstabilityError,
    ConfigurationError,
    ConvergenceError,
    NotPositiveDefiniteError,
    ShapeError,
    UnknownNameError,
)

from ._systems import (
    continuous_response,
    coupled_system,
    discrete_response,
    harmonic_amplitude,
    perturbation_gain,
    slowest_decay_rate,
)

EPS = np.finfo(float).eps
F_HAT = np.array([1.0, -0.5 + 0.3j, 0.2j])  # complex modal force amplitude
T_F = 2.56  # [s] forcing period: an integer number of steps for every Δt used below
W_F = 2 * math.pi / T_F


def _harmonic_run(dt, *, beta=0.25, gamma=0.5, n_lag=2):
    """Steady-state complex amplitude of the coupled system under Re(F e^{iωt})."""
    m, c, k, op = coupled_system(n_lag=n_lag)
    sigma = slowest_decay_rate(m, c, k, op)
    assert sigma > 0.05  # the test system is stable and well damped
    # Run for 30 decay times, so the transient from rest is below e^{-30} ≈ 1e-13 of it.
    n_per = round(T_F / dt)
    n_steps = math.ceil(30 / sigma / T_F) * n_per
    t = dt * np.arange(n_steps + 1)
    f = (F_HAT[None] * np.exp(1j * W_F * t)[:, None]).real
    nm = Newmark(m, c, k, dt, self_excited=op, beta=beta, gamma=gamma)
    _, tr = nm.run(torch.tensor(f[1:, None, :]), nm.initial_state(1, force0=f[None, 0]))
    tail = slice(n_steps - 4 * n_per, n_steps)
    q_num = harmonic_amplitude(tr.q[tail, 0].numpy(), tr.times[tail], W_F)
    return q_num, (m, c, k, op)


@pytest.mark.parametrize(("beta", "gamma"), [(0.25, 0.5), (0.3025, 0.6)])
def test_given_lagged_coupled_system_when_forced_harmonically_then_exact_discrete_steady_state(
    beta, gamma
):
    # Given a 3-mode system with full M, C, K and a self-excited operator with 2 lag sets, when
    # forced harmonically, then the steady state is the exact discrete response of Newmark(β, γ)
    # with the exact lag update, derived independently from the z-transform (see _systems), up
    # to the remaining transient (< 1e-13) and round-off.
    dt = 0.04
    q_num, (m, c, k, op) = _harmonic_run(dt, beta=beta, gamma=gamma)
    q_d = discrete_response(m, c, k, op, W_F, F_HAT, dt, beta=beta, gamma=gamma)
    assert np.abs(q_num - q_d).max() <= 1e-11 * np.abs(q_d).max()


def test_given_lagged_coupled_system_when_dt_is_halved_then_converges_to_frequency_domain_at_second_order():
    # Given the frequency-domain solution [-ω²(M - M_ae) + iω(C - C_ae) + K - K_ae - Σ A_k iω/(iω+λ_k)]⁻¹ F,
    dts = (0.04, 0.02, 0.01)
    errs = []
    for dt in dts:
        q_num, (m, c, k, op) = _harmonic_run(dt)
        q_c = continuous_response(m, c, k, op, W_F, F_HAT)
        errs.append(np.abs(q_num - q_c).max() / np.abs(q_c).max())
    # when Δt is halved twice, then the observed order log2(e(Δt)/e(Δt/2)) is 2: the error
    # expansion is c2 Δt² + c4 Δt⁴ and c4Δt²/c2 = O((ω_max Δt)²) ≤ (5.3·0.04)² ≈ 0.05 changes the
    # ratio by < 5 %, i.e. the order by < 0.07.
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 2) < 0.1), (errs, orders)
    assert errs[-1] < 5e-4  # and the solutions do converge (not only at the right rate)


def _random_forcing(n_steps, batch, n_modes, seed=0):
    return torch.tensor(np.random.default_rng(seed).normal(size=(n_steps, batch, n_modes)))


def test_given_structured_and_dense_forms_when_run_then_same_map_to_round_off():
    m, c, k, op = coupled_system()
    f = _random_forcing(3000, 4, 3)
    out = {}
    for form in ("structured", "dense"):
        nm = Newmark(m, c, k, 0.05, self_excited=op, form=form)
        s0 = nm.initial_state(4, q0=0.1 * torch.ones(4, 3), lag0=0.05 * torch.ones(4, 2, 3))
        out[form] = nm.run(f, s0, velocities=True, accelerations=True)
    (s1, t1), (s2, t2) = out["structured"], out["dense"]
    scale = t1.q.abs().max()
    # Round-off only: the two forms sum the same products in a different order; with a
    # contractive map the difference stays at a few hundred ε of the response.
    for a, b in ((t1.q, t2.q), (t1.q_dot, t2.q_dot), (t1.q_ddot, t2.q_ddot), (s1.lag, s2.lag)):
        assert (a - b).abs().max() <= 1e3 * EPS * max(scale, b.abs().max())


@pytest.mark.parametrize("tau", [1e-8, 1e-12])
def test_given_fixed_point_scheme_when_converged_then_matches_monolithic_within_derived_bound(tau):
    # Given the thesis's per-step fixed-point iteration stopped when |Δf_se|_∞ <= τ (rtol = 0),
    m, c, k, op = coupled_system()
    dt, n_steps = 0.05, 1500
    f = _random_forcing(n_steps, 3, 3, seed=2)
    mono = Newmark(m, c, k, dt, self_excited=op)
    fixed = Newmark(m, c, k, dt, self_excited=op, scheme="fixed_point", rtol=0.0, atol=tau)
    q0 = 0.2 * torch.ones(3, 3, dtype=torch.float64)
    _, tm = mono.run(f, mono.initial_state(3, q0=q0))
    _, tf = fixed.run(f, fixed.initial_state(3, q0=q0))
    assert tm.iterations == 0 and 1 < tf.iterations < fixed.max_iter
    # when compared with the monolithic solution, then they differ by no more than the response
    # of the monolithic discrete system to the stopping residual: the accepted iterate solves
    # the monolithic step exactly under the extra force r_j = f_se^(i-1) - f_se^(i), |r_j| <= τ,
    # so |δq| <= τ Σ_k |H_k| (Markov parameters of the map; see _systems.perturbation_gain),
    # plus round-off.
    gain = perturbation_gain(*mono.discrete_map(), 3, n_steps)
    bound = tau * gain + 1e3 * EPS * tm.q.abs().max().item()
    diff = (tf.q - tm.q).abs().amax(dim=(0, 1)).numpy()
    assert np.all(diff <= bound), (diff, bound)


def test_given_fixed_point_scheme_when_iteration_diverges_then_convergence_error():
    # Given an apparent mass larger than the structural mass, the fixed-point map a -> M⁻¹M_ae a
    # has a contraction factor > 1 (1.5), so the iteration cannot converge.
    m = np.eye(1)
    op = LinearSelfExcited(U=40.0, stiffness=[[0.0]], damping=[[0.0]], mass=[[1.5]])
    nm = Newmark(m, [[0.1]], [[4.0]], 0.05, self_excited=op, scheme="fixed_point")
    s0 = nm.initial_state(1, q0=[[1.0]])
    with pytest.raises(ConvergenceError, match="step 1"):
        nm.run(torch.zeros(10, 1, 1, dtype=torch.float64), s0)


def test_given_float32_when_run_then_agrees_with_float64_to_stated_tolerance():
    # Given random forcing of the coupled system (least damped coupled mode ζ ≈ 4.1 %),
    m, c, k, op = coupled_system()
    f = _random_forcing(20000, 8, 3, seed=1)
    q = {}
    for dtype in (torch.float64, torch.float32):
        nm = Newmark(m, c, k, 0.05, self_excited=op, dtype=dtype)
        _, tr = nm.run(f.to(dtype), nm.initial_state(8))
        q[dtype] = tr.q.double().numpy()
    ref, lo = q[torch.float64], q[torch.float32]
    rms = np.sqrt((ref**2).mean(axis=(0, 1)))
    # then the difference is set by rounding the map to float32: a relative perturbation
    # δ ≈ (1 + √n_s) ε₃₂/2 of the coefficients (entry rounding plus the GEMM's accumulated
    # rounding over n_s = 12 terms) changes a resonant response by ≈ δ/(2ζ) relative (half-power
    # sensitivity). Allow 10x that estimate for the RMS of the difference and for the RMS itself
    # (far inside the 0.5 % required of the engine).
    ev = np.linalg.eigvals(op.state_matrix(m, c, k))
    ev = ev[ev.imag > 0.5]
    zeta = (-ev.real / np.abs(ev)).min()
    est = (1 + math.sqrt(12)) * np.finfo(np.float32).eps / 2 / (2 * zeta)
    assert np.all(np.sqrt(((lo - ref) ** 2).mean(axis=(0, 1))) <= 10 * est * rms)
    assert np.all(np.abs(np.sqrt((lo**2).mean(axis=(0, 1))) / rms - 1) <= 10 * est)


@pytest.mark.parametrize("form", ["structured", "dense"])
def test_given_batch_when_rows_run_alone_then_results_do_not_depend_on_batch_composition(form):
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op, form=form)
    rng = np.random.default_rng(5)
    f = torch.tensor(rng.normal(size=(700, 5, 3)))
    q0 = torch.tensor(rng.normal(size=(5, 3)))
    _, full = nm.run(f, nm.initial_state(5, q0=q0))
    # Round-off only: BLAS kernels may order the sums differently for other batch widths.
    tol = 1e3 * EPS * full.q.abs().max().item()
    for r in range(5):
        _, one = nm.run(f[:, r : r + 1], nm.initial_state(1, q0=q0[r : r + 1]))
        assert (one.q[:, 0] - full.q[:, r]).abs().max() <= tol
    idx = [4, 1]
    _, sub = nm.run(f[:, idx], nm.initial_state(2, q0=q0[idx]))
    assert (sub.q - full.q[:, idx]).abs().max() <= tol


@pytest.mark.parametrize("scheme", ["monolithic", "fixed_point"])
def test_given_chunks_when_streamed_then_equal_a_single_long_run(scheme):
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op, scheme=scheme)
    f = _random_forcing(900, 3, 3, seed=4)
    s0 = nm.initial_state(3, q0=0.1 * torch.ones(3, 3, dtype=torch.float64))
    s_long, long = nm.run(f, s0, velocities=True, accelerations=True)
    state, parts = s0, []
    edges = [0, 1, 1, 130, 512, 513, 900]  # includes an empty chunk and a one-step chunk
    for a, b in itertools.pairwise(edges):
        state, tr = nm.run(f[a:b], state, velocities=True, accelerations=True)
        assert tr.first_step == a + 1
        parts.append(tr)
    assert state.step == s_long.step == 900
    tol = 1e3 * EPS * long.q.abs().max().item()
    for name in ("q", "q_dot", "q_ddot"):
        joined = torch.cat([getattr(p, name) for p in parts])
        ref = getattr(long, name)
        assert (joined - ref).abs().max() <= tol * max(1.0, ref.abs().max().item())
    for name in ("q", "q_dot", "q_ddot", "lag", "force"):
        a, b = getattr(state, name), getattr(s_long, name)
        assert (a - b).abs().max() <= tol * max(1.0, b.abs().max().item())


def test_given_state_when_run_then_output_acceleration_satisfies_equation_of_motion():
    # The acceleration output is the Newmark q̈ that satisfies the equation of motion at each step.
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op)
    f = _random_forcing(200, 2, 3, seed=6)
    s0 = nm.initial_state(2, q0=torch.ones(2, 3, dtype=torch.float64))
    s1, tr = nm.run(f, s0, velocities=True, accelerations=True)
    # Rebuild the lag states from the recorded q by the exact update, and check the residual.
    e = np.exp(-op.lag_rates * 0.05)
    g = (1 - e) / (op.lag_rates * 0.05)
    q, v, a = tr.q.numpy(), tr.q_dot.numpy(), tr.q_ddot.numpy()
    y = np.zeros((2, 2, 3))
    q_prev = s0.q.numpy()
    worst = 0.0
    for j in range(200):
        y = e[None, :, None] * y + g[None, :, None] * (q[j] - q_prev)[:, None, :]
        q_prev = q[j]
        fse = q[j] @ op.stiffness.T + v[j] @ op.damping.T + a[j] @ op.mass.T
        fse += np.einsum("kij,bkj->bi", op.lag_gains, y)
        res = a[j] @ m.T + v[j] @ c.T + q[j] @ k.T - f[j].numpy() - fse
        worst = max(worst, np.abs(res).max())
    assert worst <= 1e3 * EPS * max(1.0, np.abs(a).max() * np.abs(m).max())
    assert np.abs(s1.lag.numpy() - y).max() <= 1e3 * EPS


# ----------------------------------------------------------------------------- instability
def _unstable(dtype=torch.float64, bound=1e3):
    # Net negative damping: C - C_ae = -0.1 => growth rate σ = 0.05 /s.
    op = LinearSelfExcited(U=61.5, stiffness=[[0.0]], damping=[[0.2]], model="quasi_steady")
    return Newmark([[1.0]], [[0.1]], [[4.0]], 0.05, self_excited=op, bound=bound, dtype=dtype)


def test_given_unstable_system_when_response_passes_bound_then_instability_error_names_U_and_time():
    nm = _unstable()
    s0 = nm.initial_state(2, q0=[[1.0], [0.5]])
    before = [t.clone() for t in (s0.q, s0.q_dot, s0.q_ddot, s0.lag, s0.force)]
    zeros = torch.zeros(4000, 2, 1, dtype=torch.float64)
    with pytest.raises(AeroelasticInstabilityError, match=r"U = 61\.5 m/s") as info:
        nm.run(zeros, s0)
    err = info.value
    assert err.U == 61.5
    step = round(err.time / 0.05)
    assert err.time == pytest.approx(step * 0.05)
    # The detection is at the first step past the bound: the run up to the step before succeeds
    # and stays within the bound; the input state is untouched.
    s_ok, tr = nm.run(zeros[: step - 1], s0)
    assert tr.q.abs().max().item() <= nm.bound
    with pytest.raises(AeroelasticInstabilityError) as again:
        nm.run(zeros[:1], s_ok)
    assert again.value.time == pytest.approx(err.time)
    for a, b in zip(before, (s0.q, s0.q_dot, s0.q_ddot, s0.lag, s0.force)):
        assert torch.equal(a, b)


def test_given_float32_overflow_when_no_finite_bound_then_instability_error_for_non_finite():
    # Net damping -20: q̈ - 20q̇ + 4q = 0 grows like e^{19.8 t}, and overflows float32.
    def make(dtype):
        op = LinearSelfExcited(U=80.0, stiffness=[[0.0]], damping=[[20.1]])
        return Newmark(
            [[1.0]], [[0.1]], [[4.0]], 0.05, self_excited=op, bound=math.inf, dtype=dtype
        )

    nm = make(torch.float32)
    s0 = nm.initial_state(1, q0=[[1.0]])
    zeros = torch.zeros(2000, 1, 1)
    with pytest.raises(AeroelasticInstabilityError, match="non-finite") as info:
        nm.run(zeros, s0)
    step = round(info.value.time / 0.05)
    # The reported step is the first non-finite one: the run to the step before is finite.
    _, tr = nm.run(zeros[: step - 1], s0)
    assert torch.isfinite(tr.q).all()
    # And it is where float32 must overflow: in float64 the velocity (≈ 20 |q|, the largest of
    # q, q̇ entering the step's products) reaches float32's maximum within a few steps of it
    # (ρ = spectral radius per step, so ±3 steps is a factor ρ^±3).
    nm64 = make(torch.float64)
    _, tr64 = nm64.run(zeros.double()[:step], nm64.initial_state(1, q0=[[1.0]]), velocities=True)
    rho = nm64.spectral_radius()
    v_at = tr64.q_dot[-1].abs().max().item()
    f32max = float(np.finfo(np.float32).max)
    assert f32max / rho**3 <= v_at <= f32max * rho**3


@pytest.mark.parametrize("scheme", ["monolithic", "fixed_point"])
def test_given_unstable_system_when_iterative_scheme_then_instability_error_too(scheme):
    load = None if scheme == "fixed_point" else (lambda j, q, v: 0.0 * q)
    op = LinearSelfExcited(U=61.5, stiffness=[[0.0]], damping=[[0.2]])
    nm = Newmark(
        [[1.0]], [[0.1]], [[4.0]], 0.05, self_excited=op, bound=1e3, scheme=scheme, load=load
    )
    with pytest.raises(AeroelasticInstabilityError):
        nm.run(torch.zeros(4000, 1, 1, dtype=torch.float64), nm.initial_state(1, q0=[[1.0]]))


def test_spectral_radius_flags_the_unstable_discrete_system():
    assert _unstable().spectral_radius() > 1.0
    m, c, k, op = coupled_system()
    assert Newmark(m, c, k, 0.05, self_excited=op).spectral_radius() < 1.0


# ----------------------------------------------------------------------------- validation
def test_flops_per_step_matches_documented_count():
    n, n_lag = 30, 8
    op = LinearSelfExcited(
        U=30.0,
        stiffness=np.zeros((n, n)),
        damping=np.zeros((n, n)),
        lag_rates=np.linspace(0.1, 1, n_lag),
        lag_gains=np.zeros((n_lag, n, n)),
    )
    nm = Newmark(np.eye(n), np.eye(n), np.eye(n), 0.1, self_excited=op)
    assert nm.n_state == 300
    assert nm.flops_per_step() == 43_980
    assert nm.flops_per_step("dense") == 216_300


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"mass": [[1.0, 0.5], [0.0, 1.0]]}, ConfigurationError, "symmetric"),
        ({"mass": [[1.0, 2.0], [2.0, 1.0]]}, NotPositiveDefiniteError, "positive definite"),
        ({"mass": np.eye(3)}, ShapeError, "damping"),
        ({"dt": 0.0}, ConfigurationError, "dt"),
        ({"dt": -0.1}, ConfigurationError, "dt"),
        ({"gamma": 0.4}, ConfigurationError, "gamma"),
        ({"beta": -0.1}, ConfigurationError, "beta"),
        ({"scheme": "explicit"}, UnknownNameError, "monolithic"),
        ({"form": "sparse"}, UnknownNameError, "structured"),
        ({"dtype": torch.float16}, ConfigurationError, "dtype"),
        ({"max_iter": 0}, ConfigurationError, "max_iter"),
        ({"rtol": 0.0, "atol": 0.0}, ConfigurationError, "rtol"),
        ({"bound": -1.0}, ConfigurationError, "bound"),
        ({"load": 3.0}, ConfigurationError, "load"),
        ({"self_excited": "rational"}, ConfigurationError, "self_excited"),
        # central difference (β = 0, γ = ½) is stable only for ω_max Δt <= 2: ω = 10, Δt = 0.3
        ({"beta": 0.0, "dt": 0.3}, ConfigurationError, "dt <= 0.2"),
    ],
)
def test_given_invalid_input_when_constructing_then_clear_error(kwargs, error, match):
    args = {
        "mass": np.eye(2),
        "damping": 0.1 * np.eye(2),
        "stiffness": np.diag([1.0, 100.0]),
        "dt": 0.1,
    }
    args.update(kwargs)
    with pytest.raises(error, match=match):
        Newmark(
            args.pop("mass"), args.pop("damping"), args.pop("stiffness"), args.pop("dt"), **args
        )


def test_given_conditionally_stable_newmark_within_limit_then_accepted_and_stable():
    nm = Newmark(np.eye(2), 0.1 * np.eye(2), np.diag([1.0, 100.0]), 0.19, beta=0.0)
    assert nm.spectral_radius() <= 1.0


def test_unknown_keyword_is_an_error():
    with pytest.raises(TypeError):
        Newmark(np.eye(1), np.eye(1), np.eye(1), 0.1, theta=1.4)


def test_given_bad_run_inputs_then_clear_errors():
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op)
    s0 = nm.initial_state(2)
    with pytest.raises(ShapeError, match="forces"):
        nm.run(torch.zeros(5, 3, 3, dtype=torch.float64), s0)
    bad = torch.zeros(5, 2, 3, dtype=torch.float64)
    bad[2, 1, 0] = float("nan")
    with pytest.raises(ConfigurationError, match="finite"):
        nm.run(bad, s0)
    s32 = NewmarkState(*(t.float() for t in (s0.q, s0.q_dot, s0.q_ddot, s0.lag, s0.force)))
    with pytest.raises(ConfigurationError, match="dtype"):
        nm.run(torch.zeros(5, 2, 3), s32)
    with pytest.raises(ShapeError, match="lag0"):
        nm.initial_state(2, lag0=torch.zeros(2, 3, 3))
    with pytest.raises(ShapeError, match="self_excited"):
        Newmark(np.eye(2), np.eye(2), np.eye(2), 0.1, self_excited=op)


def test_initial_state_acceleration_satisfies_equation_of_motion():
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op)
    rng = np.random.default_rng(9)
    q0, v0, y0, f0 = (rng.normal(size=s) for s in ((2, 3), (2, 3), (2, 2, 3), (2, 3)))
    s = nm.initial_state(2, q0=q0, q_dot0=v0, lag0=y0, force0=f0, step=7)
    a = s.q_ddot.numpy()
    fse = q0 @ op.stiffness.T + v0 @ op.damping.T + a @ op.mass.T
    fse += np.einsum("kij,bkj->bi", op.lag_gains, y0)
    res = a @ m.T + v0 @ c.T + q0 @ k.T - f0 - fse
    assert np.abs(res).max() <= 100 * EPS * np.abs(a).max()
    assert s.step == 7


def test_trajectory_summary_and_plot():
    m, c, k, op = coupled_system()
    nm = Newmark(m, c, k, 0.05, self_excited=op)
    _, tr = nm.run(_random_forcing(40, 2, 3), nm.initial_state(2, step=10))
    assert tr.times[0] == pytest.approx(11 * 0.05)
    text = tr.summary()
    assert "40 steps x 2 realisations x 3 modes" in text
    rms = np.sqrt((tr.q.numpy() ** 2).mean(axis=(0, 1)))
    assert f"{rms[0]:.4g}" in text
    ax = tr.plot(modes=[0, 2], realisation=1)
    assert len(ax.lines) == 2
    np.testing.assert_allclose(ax.lines[1].get_ydata(), tr.q[:, 1, 2].numpy())
