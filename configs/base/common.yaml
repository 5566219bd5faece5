# Defaults every paper experiment shares (the MIRA paper's setup): 64 fixed training levels,
# 100 unseen evaluation levels, MiniGrid horizon 300.
seed: 0
env:
  num_envs: 16
  train_levels: {count: 64, start: 0}
eval:
  unseen_levels: {count: 100, start: 100000}
train:
  stats_window: 100
