# LavaCrossing (MiniGrid-LavaCrossingS9N1-v0, horizon 300), the paper's LavaCrossing table row.
extends: base/paper_minigrid.yaml
experiment: lavacrossing
env:
  name: lavacrossing
  size: 9
  rivers: 1
train:
  batch_size: 1024
ppo:
  learning_rate: 2.5e-4
  gae_lambda: 0.95
shaping:
  xi: {start: 0.3}
