"""torchbuffet: batched stochastic time-domain buffeting analysis of long-span bridges.

The engine simulates many independent turbulent wind realisations and the response of a bridge to
each of them as batched tensor operations (PyTorch, CPU threads). The subpackages follow the
physics::

    torchbuffet.wind       mean profiles, spectra, coherence, covariance, AR and SRM generators
    torchbuffet.structure  3-D frame FE, prestress, modal reduction (ModalModel), bridge presets
    torchbuffet.aero       section aerodynamics, buffeting loads, flutter derivatives, RFA,
                           self-excited force operators
    torchbuffet.dynamics   batched modal Newmark integration and the coupled streaming simulation
    torchbuffet.analysis   frequency-domain buffeting, flutter, statistics
    torchbuffet.cli        the Hydra front door (the only module that imports Hydra)

Conventions (stated once; every module follows them)
----------------------------------------------------
Units
    SI throughout. ``f`` is frequency in [Hz], ``omega`` is circular frequency in [rad/s]; the
    two are never mixed under one name. Power spectral densities are one-sided in Hz:
    ``∫_0^∞ S(f) df = σ²``.
Global frame (right-handed)
    x runs along the deck, the mean wind blows towards +y, z points up (x = y × z).
Deck section DOFs
    p = u_y (lateral, downwind), h = u_z (vertical, up), θ = θ_x (rotation about +x; +θ lifts the
    downwind edge, i.e. it is nose-down for the oncoming wind).
Section forces per unit length
    F_y (drag direction), F_z (up), M_x (about +x).
Static coefficients
    C_D refers to the depth D, C_L to the width B, C_M to B² (the reference lengths are fields of
    ``SectionAero``). An angle-of-attack increase is nose-up, i.e. -θ. Mean forces:
    F_y = ½ρU²D·C_D, F_z = ½ρU²B·C_L, M_x = -½ρU²B²·C_M. Slopes are per radian of nose-up angle.
Flutter derivatives
    Scanlan's, with K = ωB/U. In the frame above both members of each (motion, force) pair flip
    sign relative to Scanlan's (h, L down; α, M nose-up), so the textbook expressions hold
    unchanged for (u_z, θ_x, F_z, M_x):
    F_z = ½ρU²B [K H1* ḣ/U + K H2* B θ̇/U + K² H3* θ + K² H4* h/B],
    M_x = ½ρU²B² [K A1* ḣ/U + K A2* B θ̇/U + K² A3* θ + K² A4* h/B].
Tensor shapes
    Time series are time-major: ``(n_t, batch, n)``; a state at one step is ``(batch, n)``;
    cross-spectral matrices are ``(n_f, n_pts, n_pts)``.
Numerics and randomness
    float64 by default, float32 on request. Every function that draws random numbers takes a
    ``seed`` or ``torch.Generator``; the noise of realisation r depends only on (seed, r), never on
    the batch size or the chunk length. Nothing seeds globally.
"""

__version__ = "0.1.0"
