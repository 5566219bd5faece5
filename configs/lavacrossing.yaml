# LavaCrossing (MiniGrid-LavaCrossingS9N1-v0, horizon 300), the paper's LavaCrossing table row.
# xi: the table's single value, held while the task is not learned and falling as the success
# rate rises to 90% (the adaptive schedule, as configs/doorkey.yaml).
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
  xi: {kind: adaptive, start: 0.3, end: 0.0, success_target: 0.9}
