"""Test helper: a 2-DOF flat-plate section with Theodorsen aerodynamics, written independently of
torchbuffet's aero package.

Two independent routes to the classical flutter speed live here:

* :class:`TheodorsenOperator` — Theodorsen's lift and moment written in torchbuffet's frame
  (h = u_z up, θ = θ_x nose-down, F_z up, M_x about +x) as a modal ``.transfer(omega)`` operator
  for the p-k driver under test;
* :func:`classical_flutter` — Theodorsen's flutter determinant in *his* sign convention (h down,
  α nose-up, L up, M_α nose-up), solved by the k-method (V-g): for each reduced frequency the
  complex eigenvalue Z = (1 + ig)/ω² of (M_s + A(k)) x = Z K_s x, flutter where the artificial
  structural damping g needed for neutral motion crosses zero.

The frame change is h = -h_T, θ = -α (nose-down), F_z = L_T, M_x = -M_T.

Theodorsen (1935), with b the half-chord, a the elastic-axis position behind mid-chord in
half-chords, k = ωb/U and C(k) = H1⁽²⁾(k) / [H1⁽²⁾(k) + i H0⁽²⁾(k)]::

    L_T = πρb²(ḧ_T + Uα̇ - baα̈) + 2πρUb C(k) [ḣ_T + Uα + b(½ - a)α̇]
    M_T = πρb²[baḧ_T - Ub(½ - a)α̇ - b²(⅛ + a²)α̈] + 2πρUb²(a + ½) C(k) [ḣ_T + Uα + b(½ - a)α̇]

R. T. Jones's (1940) approximation C(k) ≈ 1 - 0.165 ik/(ik + 0.0455) - 0.335 ik/(ik + 0.3) gives a
rational model with two lag states of rates 0.0455 U/b and 0.3 U/b: :func:`jones_rfa`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import hankel2

from torchbuffet.aero.self_excited import LinearSelfExcited

JONES_A = (0.165, 0.335)
JONES_B = (0.0455, 0.3)


def theodorsen(k: np.ndarray) -> np.ndarray:
    """Theodorsen's function C(k) = F + iG, with C(0) = 1."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    out = np.ones(k.shape, dtype=complex)
    nz = k > 0
    h1, h0 = hankel2(1, k[nz]), hankel2(0, k[nz])
    out[nz] = h1 / (h1 + 1j * h0)
    return out


def jones(k: np.ndarray) -> np.ndarray:
    """R. T. Jones's rational approximation of C(k)."""
    ik = 1j * np.atleast_1d(np.asarray(k, dtype=float))
    return 1 - sum(a * ik / (ik + bb) for a, bb in zip(JONES_A, JONES_B))


@dataclass(frozen=True)
class Section:
    """Flat-plate section per unit length.

    B [m] chord, m [kg/m] mass, I [kg m²/m] mass moment of inertia about the elastic axis,
    f_h, f_alpha [Hz] uncoupled frequencies, zeta_h, zeta_alpha [-] viscous damping ratios,
    a [-] elastic axis behind mid-chord in half-chords, x_alpha [-] mass centre behind the
    elastic axis in half-chords, rho [kg/m³].
    """

    B: float = 30.0
    m: float = 20_000.0
    I: float = 2.5e6
    f_h: float = 0.2
    f_alpha: float = 0.5
    zeta_h: float = 0.0
    zeta_alpha: float = 0.0
    a: float = 0.0
    x_alpha: float = 0.0
    rho: float = 1.225

    @property
    def b(self) -> float:
        return self.B / 2

    def matrices(self):
        """(M, C, K) for the coordinates (h up, θ nose-down); the static unbalance S = m x_α b
        keeps its sign under the frame change because both coordinates flip."""
        s = self.m * self.x_alpha * self.b
        wh, wa = 2 * np.pi * self.f_h, 2 * np.pi * self.f_alpha
        mass = np.array([[self.m, s], [s, self.I]])
        damp = np.diag([2 * self.zeta_h * wh * self.m, 2 * self.zeta_alpha * wa * self.I])
        stiff = np.diag([self.m * wh**2, self.I * wa**2])
        return mass, damp, stiff


class TheodorsenOperator:
    """Q_se(ω) of the flat plate in torchbuffet's frame at one speed U [m/s]."""

    def __init__(self, section: Section, U: float, circulation=theodorsen):
        self.s, self.U, self.circulation = section, float(U), circulation

    def transfer(self, omega):
        s, U = self.s, self.U
        rho, b, a = s.rho, s.b, s.a
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        c = self.circulation(w * b / U)
        iw = 1j * w
        q = np.empty((w.size, 2, 2), dtype=complex)
        # downwash at the three-quarter chord, per unit h and per unit θ
        wh, wt = iw, U + b * (0.5 - a) * iw
        q[:, 0, 0] = -(rho * np.pi * b**2 * (-(w**2)) + 2 * np.pi * rho * U * b * c * wh)
        q[:, 0, 1] = -(
            rho * np.pi * b**2 * (U * iw + b * a * w**2) + 2 * np.pi * rho * U * b * c * wt
        )
        q[:, 1, 0] = (
            np.pi * rho * b**2 * (b * a * -(w**2)) + 2 * np.pi * rho * U * b**2 * (a + 0.5) * c * wh
        )
        q[:, 1, 1] = (
            np.pi * rho * b**2 * (-U * b * (0.5 - a) * iw + b**2 * (1 / 8 + a**2) * w**2)
            + 2 * np.pi * rho * U * b**2 * (a + 0.5) * c * wt
        )
        return q


def jones_rfa(section: Section, U: float) -> LinearSelfExcited:
    """The flat plate with Jones's C(k) as a LinearSelfExcited with two lag states.

    With s = iω and the three-quarter-chord downwash w = (s v + U e_θ) q, v = (1, b(½ - a)):
    C(s) w = U e_θ q + (1 - ΣA_i) s v q + Σ A_i (λ_i v - U e_θ) q · s/(s + λ_i), using
    s²/(s + λ) = s - λ s/(s + λ); the circulatory force is r C(s) w with
    r = (-2πρUb, 2πρUb²(a + ½)). The non-circulatory terms give C_ae and M_ae.
    """
    rho, b, a, U = section.rho, section.b, section.a, float(U)
    r = np.array([-2 * np.pi * rho * U * b, 2 * np.pi * rho * U * b**2 * (a + 0.5)])
    v = np.array([1.0, b * (0.5 - a)])
    e_t = np.array([0.0, 1.0])
    lam = np.array(JONES_B) * U / b
    stiffness = np.outer(r, U * e_t)
    damping = np.outer(r, v * (1 - sum(JONES_A)))
    damping += np.array(
        [[0.0, -np.pi * rho * b**2 * U], [0.0, -np.pi * rho * U * b**3 * (0.5 - a)]]
    )
    mass = np.array(
        [
            [-np.pi * rho * b**2, np.pi * rho * b**3 * a],
            [np.pi * rho * b**3 * a, -np.pi * rho * b**4 * (1 / 8 + a**2)],
        ]
    )
    gains = np.stack([np.outer(r, ai * (li * v - U * e_t)) for ai, li in zip(JONES_A, lam)])
    return LinearSelfExcited(
        U=U,
        stiffness=stiffness,
        damping=damping,
        mass=mass,
        lag_rates=lam,
        lag_gains=gains,
        model="rational",
    )


def classical_flutter(section: Section, k_grid=None):
    """Classical flutter speed [m/s] and frequency [Hz] by the k-method in Theodorsen's frame.

    Only for an undamped structure (the k-method's g is the *required* hysteretic damping).
    Returns the lowest-speed crossing of g from negative to positive.
    """
    if section.zeta_h or section.zeta_alpha:
        raise ValueError("classical_flutter: the k-method reference is for zeta = 0")
    rho, b, a = section.rho, section.b, section.a
    s = section.m * section.x_alpha * section.b
    ms = np.array([[section.m, s], [s, section.I]])
    ks = np.diag(
        [section.m * (2 * np.pi * section.f_h) ** 2, section.I * (2 * np.pi * section.f_alpha) ** 2]
    )

    def aero(k):
        # Generalised forces (-L_T on h_T, M_T on α) per unit motion at ω = 1, U = b/k; at
        # fixed k every term scales with ω², so for any ω the force is ω² · aero(k) x.
        U = b / k
        c = theodorsen(k)[0]
        out = np.empty((2, 2), dtype=complex)
        for j, (h, al) in enumerate(((1.0, 0.0), (0.0, 1.0))):
            hd, hdd, ad, add = 1j * h, -h, 1j * al, -al
            w3 = hd + U * al + b * (0.5 - a) * ad
            lift = (
                np.pi * rho * b**2 * (hdd + U * ad - b * a * add) + 2 * np.pi * rho * U * b * c * w3
            )
            mom = (
                np.pi
                * rho
                * b**2
                * (b * a * hdd - U * b * (0.5 - a) * ad - b**2 * (1 / 8 + a**2) * add)
                + 2 * np.pi * rho * U * b**2 * (a + 0.5) * c * w3
            )
            out[:, j] = (-lift, mom)
        return out

    def roots(k):
        # -ω² M_s x + (1 + ig) K_s x = ω² aero(k) x  ⇔  (M_s + aero) x = Z K_s x
        z = np.linalg.eigvals(np.linalg.solve(ks, ms + aero(k)))
        w = 1 / np.sqrt(z.real)
        g = z.imag / z.real
        o = np.argsort(w)
        return w[o], g[o]

    ks_grid = np.geomspace(4.0, 0.02, 2000) if k_grid is None else k_grid
    best = None
    prev = None
    for k in ks_grid:  # decreasing k = increasing speed
        _, g = roots(k)
        if prev is not None:
            for j in range(2):
                if prev[1][j] < 0 <= g[j]:
                    kk = brentq(lambda x, j=j: roots(x)[1][j], k, prev[0], xtol=1e-14)
                    ww = roots(kk)[0][j]
                    U = ww * b / kk
                    if best is None or U < best[0]:
                        best = (U, ww / (2 * np.pi))
        prev = (k, g)
    return best
