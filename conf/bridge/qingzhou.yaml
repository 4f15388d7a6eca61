# The Qingzhou cable-stayed bridge (thesis Chapter 6): fish-bone FE model calibrated to Table 6.3,
# reduced to its lowest modes at the 87 deck load points (torchbuffet.structure.bridges.qingzhou).
name: qingzhou
# true: prestressed modes, K + K_G at the dead-load equilibrium ("case 1" of Table 6.3);
# false: elastic K without the initial cable tension ("case 2").
prestressed: true
# number of modes kept (with f_max: an upper bound)
n_modes: 30
# [Hz] keep the modes below this frequency (null: just n_modes)
f_max: null
damping:
  # thesis_rayleigh: the APDL script's ALPHAD = 0.001779 1/s, BETAD = 0.02743 s as printed
  #   (ERRATA 6): zeta ~ 2.0 % at 0.222 Hz, ~5 % at 0.55 Hz. The thesis's own setting; with it the
  #   quasi-steady self-excited model is stable up to ~130 m/s.
  # modal: the same ratio for every mode (ratio below). Note: with 0.5 % the quasi-steady model
  #   predicts a torsional instability near 26 m/s (its C'_M > 0 gives negative torsional damping).
  # rayleigh: your own alpha [1/s] and beta [s].
  kind: thesis_rayleigh
  ratio: 0.005
  alpha: null
  beta: null
# Use modes from another FE program instead of the built-in model: the stem of a saved
# ModalModel (NPZ + JSON), or a folder holding modes.csv and shapes.csv (format:
# torchbuffet.structure.modal). null: the built-in Qingzhou model.
modal_file: null
