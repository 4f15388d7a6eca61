# Deck section aerodynamics of the Qingzhou bridge (Section 6.4, Appendix 2; ERRATA 3-5, 8, 11).
rho: 1.225                # [kg/m^3]; the APDL script uses 1.237
drag_reference: D         # C_D = 1.365 on the depth D = 2.69 m (ERRATA 5); "B" reproduces the APDL
# Aerodynamic admittance of the buffeting forces: unity (the thesis's choice) or sears (in the
# time domain its rational filter with sears_poles poles, whose error against the exact Sears
# function is reported; the frequency-domain cross-check uses the same filter). liepmann and
# davenport are |chi|^2 models: frequency-domain only (scripts/frequency_domain_qingzhou.py).
admittance: unity
sears_poles: 3
# Flutter derivatives (Appendix 2) used by the rational and tabulated models
derivatives:
  attack_angle: 0.0       # [deg] -3, 0 or 3
  h4_a4: zero             # ERRATA 11: "zero" or "minus_k_h2" (the thesis's relation 6.2)
  extrapolation: clamp    # outside the tested U/(fB): clamp (with a warning), scaled, or error
# Rational-function fit (Eq. 5.19, ERRATA 8-9)
rfa:
  n_lags: 2
  apparent_mass: false
  poles: per_pair         # or "shared" (Roger: fewer lag states)
