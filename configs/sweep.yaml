# m2r sweep configs/sweep.yaml [--address HEAD:6379] [--max-concurrent 2] [--out runs/sweep]
# 2 variants × 2 seeds = 4 Ray Tune trials of baselines/train.py, each scored on Track-v0's validation set
# (configs/protocol.yaml) every val_freq env steps; a few minutes on a 2-core machine (docs/scaling.md).
# A real sweep: steps of the order of 3e5 and val_freq 5e4, as in docs/results.md.
train:                      # baselines/train.py options of every trial (--algo ppo --mode residual ...)
  algo: ppo
  env: m2r_gym/Track-v0
  mode: residual
  steps: 4096
  val_freq: 1024
  hyperparams:              # --hyperparams KEY:VALUE, over configs/ppo.yml
    n_steps: 256
    batch_size: 128
seeds: [0, 1]
variants:                   # name → options over train's (hyperparams and env_kwargs merged key by key)
  default: {}
  residual_scale_0.01:
    env_kwargs:             # --env-kwargs residual_scale:0.01
      residual_scale: 0.01
