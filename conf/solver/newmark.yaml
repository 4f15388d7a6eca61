# Batched modal Newmark-beta integration.
beta: 0.25
gamma: 0.5                   # average acceleration: unconditionally stable, no numerical damping
substeps: 1                  # Newmark steps per wind step (forces interpolated linearly)
scheme: monolithic           # or "fixed_point" (the thesis's per-step iteration, Section 5.3.3)
rtol: null                   # iteration tolerance of fixed_point / the non-linear load
max_iter: 50
# wind steps simulated before recording: "auto" = 3 / (slowest decay rate of the coupled system),
# a number of seconds (float) or steps (int)
burn_in: auto
