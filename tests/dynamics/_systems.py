"""Test systems and independent references for the Newmark integrator tests."""

from __future__ import annotations

import numpy as np

from torchbuffet.aero.self_excited import LinearSelfExcited


def coupled_system(n_lag: int = 2, seed: int = 3):
    """A 3-mode system with full (coupled) M, C, K and a self-excited operator with lag states.

    M is full SPD, K full SPD, C is Rayleigh damping αM + βK (not diagonal in the modal basis of
    M and K when M is full); the self-excited operator is small enough that the coupled system is
    well damped (checked by the callers through ``state_matrix``).
    """
    rng = np.random.default_rng(seed)
    n = 3
    r = rng.normal(size=(n, n))
    m = np.eye(n) + 0.1 * (r + r.T) / 2
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    k = q @ np.diag([2.0, 3.5, 5.0]) ** 2 @ q.T
    c = 0.08 * m + 0.02 * k
    op = LinearSelfExcited(
        U=25.0,
        stiffness=0.15 * rng.normal(size=(n, n)),
        damping=0.04 * rng.normal(size=(n, n)),
        mass=0.02 * rng.normal(size=(n, n)),
        lag_rates=np.linspace(0.6, 2.5, n_lag),
        lag_gains=0.15 * rng.normal(size=(n_lag, n, n)),
        model="rational",
    )
    return m, c, k, op


def slowest_decay_rate(m, c, k, op) -> float:
    """[1/s] -max Re(eigenvalue) of the coupled continuous system (> 0 when stable)."""
    return float(-np.linalg.eigvals(op.state_matrix(m, c, k)).real.max())


def continuous_response(m, c, k, op, omega: float, force: np.ndarray) -> np.ndarray:
    """Frequency-domain steady state [-ω²(M - M_ae) + iω(C - C_ae) + K - K_ae - Σ...]⁻¹ F."""
    lag = sum(
        (a * (1j * omega / (1j * omega + lam)) for lam, a in zip(op.lag_rates, op.lag_gains)),
        np.zeros_like(m, dtype=complex),
    )
    d = -(omega**2) * (m - op.mass) + 1j * omega * (c - op.damping) + k - op.stiffness - lag
    return np.linalg.solve(d, force)


def discrete_response(m, c, k, op, omega, force, dt, beta=0.25, gamma=0.5) -> np.ndarray:
    """Exact steady state of Newmark(β, γ) with the exact lag update to f_j = Re(F e^{iωjΔt}).

    Derived independently of the integrator from the z-transform (z = e^{iωΔt}) of Newmark's
    relations, (z-1)Q = ΔtV + Δt²((½-β) + βz)A and (z-1)V = Δt((1-γ) + γz)A, of the lag update
    (z - e_k)Y_k = g_k(z - 1)Q, and of the equation of motion at every step.
    """
    z = np.exp(1j * omega * dt)
    s_a = (z - 1) / (dt * ((1 - gamma) + gamma * z))  # A = s_a V
    s_v = (z - 1) / (dt + dt**2 * ((0.5 - beta) + beta * z) * s_a)  # V = s_v Q
    e = np.exp(-op.lag_rates * dt)
    g = (1 - e) / (op.lag_rates * dt)
    lag = sum(
        (a * gk * (z - 1) / (z - ek) for a, gk, ek in zip(op.lag_gains, g, e)),
        np.zeros_like(m, dtype=complex),
    )
    d = s_v * s_a * (m - op.mass) + s_v * (c - op.damping) + k - op.stiffness - lag
    return np.linalg.solve(d, force)


def harmonic_amplitude(q: np.ndarray, t: np.ndarray, omega: float) -> np.ndarray:
    """Complex amplitude Q of q(t) = Re(Q e^{iωt}), from samples spanning whole periods.

    q has shape (n_t, ...); with an integer number of periods the discrete Fourier projection is
    exact for a pure sinusoid at ω.
    """
    w = np.exp(-1j * omega * t)
    return 2 * np.tensordot(w, q, axes=(0, 0)) / len(t)


def perturbation_gain(A, B0, B1, n_modes: int, n_steps: int) -> np.ndarray:
    """Σ_k |Eq H_k| row sums: the bound on |δq| per unit ∞-norm of a force perturbation.

    For x_{j+1} = A x_j + B0 u_j + B1 u_{j+1} and perturbations r_j of u with |r_j|_∞ <= τ and
    r_0 = 0, δq_N = Σ_k Eq H_k r_{N-k} with H_0 = B1, H_k = A^k B1 + A^{k-1} B0, so
    |δq_N| <= τ Σ_k |Eq H_k| 1 (row sums). The sum is nondecreasing in N, so the value for
    n_steps bounds every earlier step too. Returns shape (n_modes,).
    """
    total = np.abs(B1[:n_modes]).sum(axis=1)
    power = np.eye(A.shape[0])  # A^{k-1}
    for _ in range(1, n_steps):
        h = A @ (power @ B1) + power @ B0
        total += np.abs(h[:n_modes]).sum(axis=1)
        power = A @ power
    return total
