"""Newmark on single- and few-degree-of-freedom systems against closed forms."""

import math

import numpy as np
import pytest
import torch

from torchbuffet.dynamics import Newmark

EPS = np.finfo(float).eps


def _free(nm, n_steps, q0, v0):
    s0 = nm.initial_state(1, q0=[[q0]], q_dot0=[[v0]])
    _, tr = nm.run(torch.zeros(n_steps, 1, 1, dtype=torch.float64), s0, velocities=True)
    t = tr.times
    return t, tr.q[:, 0, 0].numpy(), tr.q_dot[:, 0, 0].numpy()


@pytest.mark.parametrize("scheme", ["monolithic", "fixed_point"])
def test_given_undamped_sdof_when_free_vibration_then_exact_discrete_newmark_solution(scheme):
    # Given an undamped oscillator (ω = 2π rad/s) and average-acceleration Newmark at ωΔt = 0.314,
    # when it vibrates freely for 100 periods,
    omega, dt, n_steps, q0, v0 = 2 * math.pi, 0.05, 2000, 1.0, 0.5
    nm = Newmark([[1.0]], [[0.0]], [[omega**2]], dt, scheme=scheme)
    t, q, v = _free(nm, n_steps, q0, v0)
    # then it follows the exact discrete solution: the trapezoidal (Cayley) map has eigenvalues
    # e^{±iω̄Δt} with ω̄Δt = 2 arctan(ωΔt/2) and the continuous eigenvectors (1, ±iω), so
    # q_j = q0 cos ω̄t_j + (v0/ω) sin ω̄t_j with no amplitude decay.
    wbar = 2 * math.atan(omega * dt / 2) / dt
    q_ex = q0 * np.cos(wbar * t) + v0 / omega * np.sin(wbar * t)
    v_ex = -q0 * omega * np.sin(wbar * t) + v0 * np.cos(wbar * t)
    amp = math.hypot(q0, v0 / omega)
    # Round-off only: each step adds a few ε of relative error in phase and amplitude, which
    # accumulates at most linearly: N·10ε·amplitude.
    tol = n_steps * 10 * EPS * amp
    assert np.abs(q - q_ex).max() <= tol
    assert np.abs(v - v_ex).max() <= tol * omega


def test_given_damped_sdof_when_free_vibration_then_exact_discrete_solution():
    # Given ζ = 5 % and average acceleration, when it vibrates freely,
    omega, zeta, dt, n_steps = 2 * math.pi, 0.05, 0.04, 1000
    nm = Newmark([[1.0]], [[2 * zeta * omega]], [[omega**2]], dt)
    _, q, v = _free(nm, n_steps, 1.0, 0.0)
    # then x_j = V diag(z^j) V⁻¹ x_0 with the continuous eigenvectors V and z = (1 + sΔt/2)/(1 - sΔt/2)
    # for the continuous eigenvalues s (trapezoidal rule on the first-order form).
    a = np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]])
    s, vec = np.linalg.eig(a)
    z = (1 + s * dt / 2) / (1 - s * dt / 2)
    coef = np.linalg.solve(vec, [1.0, 0.0])
    x = (vec[None] * (z[None, :] ** np.arange(1, n_steps + 1)[:, None] * coef)[:, None, :]).sum(-1)
    # Round-off only (as above), N·10ε.
    assert np.abs(q - x[:, 0].real).max() <= n_steps * 10 * EPS
    assert np.abs(v - x[:, 1].real).max() <= n_steps * 10 * EPS * omega


@pytest.mark.parametrize("dt", [0.05, 0.025])
def test_given_undamped_sdof_when_compared_with_continuous_then_period_error_is_second_order(dt):
    # Given the continuous solution q = q0 cos ωt + (v0/ω) sin ωt,
    omega, q0, v0, n_steps = 2 * math.pi, 1.0, 0.5, round(50 / dt)
    nm = Newmark([[1.0]], [[0.0]], [[omega**2]], dt)
    t, q, _ = _free(nm, n_steps, q0, v0)
    # when the observed numerical frequency is read from the three-term recurrence (exact for a
    # sampled sinusoid: q_{j+1} + q_{j-1} = 2 cos(ω̄Δt) q_j),
    big = np.abs(q[1:-1]) > 0.5
    cos_wd = (q[2:] + q[:-2])[big] / (2 * q[1:-1][big])
    wbar = np.arccos(np.median(cos_wd)) / dt
    # then the period elongation ω/ω̄ - 1 = (ωΔt)²/12 - (ωΔt)⁴/180 + O((ωΔt)⁶),
    x = omega * dt
    elongation = omega / wbar - 1
    assert abs(elongation - (x**2 / 12 - x**4 / 180)) <= x**6 / 100
    # and the displacement error grows no faster than the phase-error bound
    # |q - q_exact| <= A |ω - ω̄| t with |ω - ω̄| <= ω (ωΔt)²/12 (arctan y >= y - y³/3),
    # which it nearly attains (the error is the period error, not something else).
    amp = math.hypot(q0, v0 / omega)
    err = np.abs(q - (q0 * np.cos(omega * t) + v0 / omega * np.sin(omega * t)))
    bound = amp * omega * t * x**2 / 12 + 1e-12
    assert np.all(err <= bound)
    assert err.max() >= 0.5 * bound.max()


def test_given_damped_sdof_when_forced_harmonically_then_closed_form_steady_state():
    # Given m = 1, ω_n = 2π, ζ = 5 % forced by cos(ω t) at ω = 0.8 ω_n with 50 steps per period,
    wn, zeta, wf, dt = 2 * math.pi, 0.05, 0.8 * 2 * math.pi, 0.025
    n_steps = 4000  # 100 s: the transient has decayed to e^{-ζω_n t} ≈ 2e-14
    nm = Newmark([[1.0]], [[2 * zeta * wn]], [[wn**2]], dt)
    t_all = dt * np.arange(1, n_steps + 1)
    f = torch.tensor(np.cos(wf * t_all)).reshape(-1, 1, 1)
    _, tr = nm.run(f, nm.initial_state(1, force0=[[1.0]]))
    # when the complex amplitude is read from the last 8 periods (400 samples),
    tail = slice(n_steps - 400, n_steps)
    q_num = 2 * np.sum(tr.q[tail, 0, 0].numpy() * np.exp(-1j * wf * t_all[tail])) / 400

    def d(w):
        return -(w**2) + 2j * zeta * wn * w + wn**2

    q_cont = 1 / d(wf)
    # then it is the method's known steady state: average acceleration responds to sampled
    # harmonic input exactly as the continuous system at the warped frequency
    # ω̃ = (2/Δt) tan(ωΔt/2) (trapezoidal rule = bilinear transform), up to the transient left;
    w_tilde = 2 / dt * math.tan(wf * dt / 2)
    assert abs(q_num - 1 / d(w_tilde)) <= 1e-10 * abs(q_cont)
    # and it differs from the continuous closed form by the method's O((ωΔt)²) error,
    # |ΔQ|/|Q| ≈ |d'(ω)/d(ω)| · ω(ωΔt)²/12 (first order in the frequency warp; the next term is
    # smaller by O((ωΔt)²) ≈ 2 %, hence ± 5 %).
    est = abs((-2 * wf + 2j * zeta * wn) / d(wf)) * wf * (wf * dt) ** 2 / 12
    rel = abs(q_num - q_cont) / abs(q_cont)
    assert 0.95 * est <= rel <= 1.05 * est


def _random_spd(n, rng, scale):
    r = rng.normal(size=(n, n))
    return scale * (r @ r.T / n + np.eye(n))


@pytest.mark.parametrize(
    ("scheme", "form"),
    [("monolithic", "structured"), ("monolithic", "dense"), ("fixed_point", "structured")],
)
def test_given_undamped_coupled_system_when_average_acceleration_then_energy_is_conserved(
    scheme, form
):
    # Given an undamped 4-DOF system with full M and K, and large steps (ω_max Δt ≈ 1.6),
    rng = np.random.default_rng(7)
    m, k = _random_spd(4, rng, 1.0), _random_spd(4, rng, 20.0)
    w_max = math.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real.max())
    dt, n_steps = 1.6 / w_max, 5000
    nm = Newmark(m, np.zeros((4, 4)), k, dt, scheme=scheme, form=form, rtol=0, atol=1e-14)
    s0 = nm.initial_state(3, q0=rng.normal(size=(3, 4)), q_dot0=rng.normal(size=(3, 4)))
    _, tr = nm.run(torch.zeros(n_steps, 3, 4, dtype=torch.float64), s0, velocities=True)
    q, v = tr.q.numpy(), tr.q_dot.numpy()
    energy = 0.5 * np.einsum("tbi,ij,tbj->tb", v, m, v) + 0.5 * np.einsum("tbi,ij,tbj->tb", q, k, q)
    e0 = 0.5 * np.einsum("bi,ij,bj->b", s0.q_dot.numpy(), m, s0.q_dot.numpy()) + 0.5 * np.einsum(
        "bi,ij,bj->b", s0.q.numpy(), k, s0.q.numpy()
    )
    # then the discrete energy ½q̇ᵀMq̇ + ½qᵀKq is an exact invariant of the trapezoidal (Cayley)
    # map, so it drifts only by round-off: at most N·10ε relative over N steps.
    drift = np.abs(energy / e0 - 1).max()
    assert drift <= n_steps * 10 * EPS


def test_given_numerically_damped_newmark_when_undamped_then_energy_decays():
    # Given γ = 0.6, β = (γ + ½)²/4 (Hilber's dissipative choice), the same undamped system loses
    # energy (a check that the energy test above can fail): at ω_max Δt ≈ 1.6 the spectral radius
    # of the highest mode is well below 1.
    rng = np.random.default_rng(7)
    m, k = _random_spd(4, rng, 1.0), _random_spd(4, rng, 20.0)
    w_max = math.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real.max())
    nm = Newmark(m, np.zeros((4, 4)), k, 1.6 / w_max, gamma=0.6, beta=0.3025)
    assert nm.spectral_radius() < 1 - 1e-3
    s0 = nm.initial_state(1, q0=rng.normal(size=(1, 4)))
    _, tr = nm.run(torch.zeros(2000, 1, 4, dtype=torch.float64), s0, velocities=True)
    q, v = tr.q[-1, 0].numpy(), tr.q_dot[-1, 0].numpy()
    e_end = 0.5 * v @ m @ v + 0.5 * q @ k @ q
    e0 = 0.5 * s0.q[0].numpy() @ k @ s0.q[0].numpy()
    assert e_end < 0.99 * e0
