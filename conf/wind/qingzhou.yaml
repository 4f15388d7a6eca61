# Turbulent wind at the deck load points (thesis Section 6.3, ERRATA 1, 2, 7, 15, 16).
# The mean speed U (top-level key) is the speed at deck height; the log law through it with the
# roughness z0 gives U10 and the friction velocity (ERRATA 7: Section 6.3's convention).
z0: 0.01                  # [m] roughness length
deck_height: 55.0         # [m] used for the built-in field; a user ModalModel's z is used instead
# Davenport's K: "consistent" = (kappa / ln(10/z0))^2 (~0.00335), "matlab" = 0.00215, or a number
davenport_K: consistent
u_spectrum: davenport
w_spectrum: lumley_panofsky  # ERRATA 2; "panofsky_printed" for the form printed as (6.2)
coherence:
  Cx: 8.0                 # Davenport decay coefficients (4.9) on (dx, dy, dz)
  Cy: 16.0
  Cz: 10.0
  C_w: 8.0                # w coherence (3.24)
dt: 0.1                   # [s] time step of the wind (and of the output)
# Generator: "ar" (the thesis's multivariate AR model, streamed) or "srm" (spectral representation,
# Shinozuka-Deodatis with the FFT: a cross-check; it synthesises whole records, so memory grows
# with mc.n_t x mc.batch, and the ar_* keys below are unused)
method: ar
# SRM frequency indexing: "single" (one frequency set for all columns: exact ensemble statistics,
# which is what the Monte Carlo estimates; builds in seconds) or "double" (Deodatis: every single
# record ergodic, but 87x the factorisations: about 2 min to build and 7x slower to run here)
srm_indexing: single
# AR order: "fidelity" (smallest p with S_AR within +-10 % of the target over 0.05-1 Hz and the
# neighbouring coherence within +-0.05; ERRATA 16), "aic" (the thesis's criterion), or an integer.
ar_order: fidelity
p_max: 128                # largest order scanned by a criterion
# upper limit of the covariance integral (4.7): "nyquist" (default, ERRATA 15), "folded" or [Hz]
f_max: nyquist
