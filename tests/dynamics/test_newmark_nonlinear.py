"""The non-linear load path: predictor-corrector iteration on a state-dependent modal load."""

import math

import numpy as np
import pytest
import torch
from scipy.integrate import solve_ivp

from torchbuffet.aero.self_excited import LinearSelfExcited
from torchbuffet.dynamics import Newmark
from torchbuffet.errors import ConvergenceError, ShapeError

from ._systems import coupled_system, perturbation_gain

EPS = np.finfo(float).eps


def test_given_linear_load_as_callable_when_iterated_then_reproduces_monolithic_linear_result():
    # Given quasi-steady-type linear aeroelastic stiffness and damping, once as a
    # LinearSelfExcited (monolithic, exact) and once as a callable load (iterated),
    m, c, k, _ = coupled_system()
    rng = np.random.default_rng(21)
    k_l, c_l = 0.3 * rng.normal(size=(3, 3)), 0.05 * rng.normal(size=(3, 3))
    k_lt, c_lt = torch.tensor(k_l.T), torch.tensor(c_l.T)

    def load(j, q, v):
        return q @ k_lt + v @ c_lt

    tau, dt, n_steps = 1e-10, 0.05, 1200
    op = LinearSelfExcited(U=20.0, stiffness=k_l, damping=c_l, model="quasi_steady")
    mono = Newmark(m, c, k, dt, self_excited=op)
    it = Newmark(m, c, k, dt, load=load, rtol=0.0, atol=tau)
    f = torch.tensor(rng.normal(size=(n_steps, 4, 3)))
    q0 = torch.tensor(rng.normal(size=(4, 3)))
    _, tm = mono.run(f, mono.initial_state(4, q0=q0))
    _, ti = it.run(f, it.initial_state(4, q0=q0))
    # then they agree within the response of the monolithic map to the stopping residual
    # (|Δload|_∞ <= τ per step; see test_newmark's fixed-point test) plus round-off.
    bound = tau * perturbation_gain(*mono.discrete_map(), 3, n_steps)
    bound = bound + 1e3 * EPS * tm.q.abs().max().item()
    assert np.all((ti.q - tm.q).abs().amax(dim=(0, 1)).numpy() <= bound)


def test_given_fixed_point_scheme_with_a_load_then_same_as_monolithic_with_the_load():
    m, c, k, op = coupled_system()

    def load(j, q, v):
        return -0.5 * q**3 - 0.1 * v * v.abs()

    f = torch.tensor(np.random.default_rng(3).normal(size=(400, 2, 3)))
    res = []
    for scheme in ("monolithic", "fixed_point"):
        nm = Newmark(m, c, k, 0.05, self_excited=op, load=load, scheme=scheme, rtol=0, atol=1e-13)
        res.append(nm.run(f, nm.initial_state(2, q0=torch.ones(2, 3, dtype=torch.float64)))[1])
    # Both iterate to |Δforce| <= 1e-13 on the same discrete equations; the response to that
    # residual is bounded by ~1e-13 times the map's gain (≈ 5 for this system, see test_newmark).
    assert (res[0].q - res[1].q).abs().max() <= 1e-11


def _duffing_reference(t_eval, q0, v0, params):
    m, c, k, k3, c2, amp, w = params

    def rhs(t, x):
        q, v = x
        return [v, (amp * math.cos(w * t) - c * v - k * q - k3 * q**3 - c2 * v * abs(v)) / m]

    sol = solve_ivp(
        rhs, (0, t_eval[-1]), [q0, v0], method="DOP853", t_eval=t_eval, rtol=1e-12, atol=1e-14
    )
    assert sol.success
    return sol.y[0]


def test_given_duffing_with_quadratic_damping_when_refined_then_second_order_to_solve_ivp():
    # Given m q̈ + c q̇ + k q = F cos ωt + l(q, q̇), with l = -k3 q³ - c2 q̇|q̇| (hardening spring and
    # velocity-squared damping) as a non-linear load, against a DOP853 reference at rtol 1e-12,
    params = (1.0, 0.25, (2 * math.pi) ** 2, 200.0, 0.5, 5.0, 5.0)
    m, c, k, k3, c2, amp, w = params
    q0, v0, t_end = 0.3, 0.0, 10.0

    def load(j, q, v):
        return -k3 * q**3 - c2 * v * v.abs()

    errs = []
    for dt in (0.01, 0.005, 0.0025):
        n = round(t_end / dt)
        t = dt * np.arange(n + 1)
        nm = Newmark([[m]], [[c]], [[k]], dt, load=load, rtol=1e-13)
        f = torch.tensor(amp * np.cos(w * t)).reshape(-1, 1, 1)
        s0 = nm.initial_state(1, q0=[[q0]], q_dot0=[[v0]], force0=f[0])
        _, tr = nm.run(f[1:], s0)
        ref = _duffing_reference(t[1:], q0, v0, params)
        errs.append(np.abs(tr.q[:, 0, 0].numpy() - ref).max())
    # when Δt is halved, then the error falls 4x: Newmark (average acceleration) is second order,
    # the load iteration is converged far below the discretisation error (rtol 1e-13) and the
    # reference error (~1e-11) is 1e-4 of the finest error. Asymptotic within O((ω_eff Δt)²) < 1 %
    # (k3 q³ reaches ≈ 45 % of k q; ω_eff ≈ 9 rad/s), so the order is within 0.1 of 2.
    orders = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(np.abs(orders - 2) < 0.1), (errs, orders)


def test_given_stiff_load_when_corrector_cannot_contract_then_convergence_error():
    # Given a load -100 q on m = k = 1 with Δt = 1: the corrector map l -> -100 βΔt² S⁻¹ l has
    # factor 100·0.25/1.25 = 20 > 1, so the iteration diverges.
    nm = Newmark([[1.0]], [[0.0]], [[1.0]], 1.0, load=lambda j, q, v: -100.0 * q)
    with pytest.raises(ConvergenceError, match="load iteration at step 1"):
        nm.run(torch.zeros(5, 1, 1, dtype=torch.float64), nm.initial_state(1, q0=[[1.0]]))


def test_given_load_with_wrong_shape_then_shape_error():
    nm = Newmark([[1.0]], [[0.0]], [[1.0]], 0.1, load=lambda j, q, v: q.sum())
    with pytest.raises(ShapeError, match="load"):
        nm.initial_state(2)


def test_load_receives_the_global_step_index():
    seen = []

    def load(j, q, v):
        seen.append(j)
        return torch.zeros_like(q)

    nm = Newmark([[1.0]], [[0.0]], [[1.0]], 0.1, load=load)
    s = nm.initial_state(1, step=10)
    s, _ = nm.run(torch.zeros(3, 1, 1, dtype=torch.float64), s)
    nm.run(torch.zeros(2, 1, 1, dtype=torch.float64), s)
    assert sorted(set(seen)) == [10, 11, 12, 13, 14, 15]
