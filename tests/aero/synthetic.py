"""Synthetic ModalModels for the aerodynamic tests: a simply supported deck with sine modes.

Each mode has one or more components (p, h, θ) proportional to sin(jπx/L). The rotations are the
exact derivatives, θ_z = dp/dx and θ_y = -dh/dx, so the consistent (Hermitian) element matrices
see the true slopes. Integrals of products over [0, L] are closed-form:
∫ sin(aπx/L) sin(bπx/L) dx = L/2 δ_ab.
"""

from __future__ import annotations

import numpy as np

from torchbuffet.structure.modal import ModalModel

#: (wave number, amplitudes (p, h, θ), frequency [Hz], type) of the default modes.
DEFAULT_MODES = (
    (1, (0.0, 1.0, 0.0), 0.25, "vertical"),
    (1, (0.0, 0.0, 1.0), 0.60, "torsional"),
    (1, (1.0, 0.0, 0.0), 0.15, "lateral"),
    (2, (0.0, 1.0, 0.0), 0.45, "vertical"),
    (2, (0.0, 0.2, 0.5), 0.90, "coupled"),
)


def sine_deck(
    n_pts: int = 41,
    length: float = 600.0,
    *,
    modes=DEFAULT_MODES,
    x=None,
    masses=None,
    damping: float = 0.005,
) -> ModalModel:
    """A simply supported deck [0, length] with sine modes at ``n_pts`` points (or at ``x``)."""
    x = np.linspace(0.0, length, n_pts) if x is None else np.asarray(x, dtype=float)
    n = len(modes)
    shapes = np.zeros((x.size, 3, n))
    rot = np.zeros((x.size, 2, n))
    for m, (j, amp, _, _) in enumerate(modes):
        k = j * np.pi / length
        s, c = np.sin(k * x), k * np.cos(k * x)
        shapes[:, :, m] = np.outer(s, amp)
        rot[:, 0, m] = -amp[1] * c  # θ_y = -dh/dx
        rot[:, 1, m] = amp[0] * c  # θ_z = dp/dx
    coords = np.column_stack([x, np.zeros_like(x), np.full_like(x, 50.0)])
    return ModalModel(
        frequencies=[f for _, _, f, _ in modes],
        damping_ratios=np.full(n, damping),
        shapes=shapes,
        coordinates=coords,
        rotations=rot,
        generalised_masses=np.full(n, 2.0e6) if masses is None else masses,
        mode_types=tuple(t for *_, t in modes),
        name="sine deck",
    )


def exact_projections(length: float = 600.0, modes=DEFAULT_MODES) -> np.ndarray:
    """Closed-form G[r, s] = ∫ φ_r φ_sᵀ dx of the sine modes, shape (3, 3, n_modes, n_modes)."""
    n = len(modes)
    g = np.zeros((3, 3, n, n))
    for a, (ja, amp_a, _, _) in enumerate(modes):
        for b, (jb, amp_b, _, _) in enumerate(modes):
            if ja == jb:
                g[:, :, a, b] = np.outer(amp_a, amp_b) * length / 2
    return g
