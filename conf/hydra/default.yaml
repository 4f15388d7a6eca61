# Hydra's own settings: where runs and sweeps are written, and the sweep aggregator.
run:
  dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
sweep:
  dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra.job.num}_${hydra.job.override_dirname}
job:
  chdir: false
  config:
    override_dirname:
      exclude_keys: [progress, threads]
callbacks:
  aggregate:
    # After a multirun, collects every job's results.json into sweep_summary.json and
    # rms_vs_speed.png (Fig. 6.34).
    _target_: torchbuffet.cli.AggregateSweep
