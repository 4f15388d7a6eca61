# A fast smoke run (seconds): few, short realisations.
defaults:
  - default
  - _self_
n_realisations: 8
batch: 8
n_t: 1024
psd_segment: 256
