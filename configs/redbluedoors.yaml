# RedBlueDoors (MiniGrid-RedBlueDoors-6x6-v0, horizon 300), the paper's RedBlueDoor table row.
# xi: the table's single value, held while the task is not learned and falling as the success
# rate rises to 90% (the adaptive schedule, as configs/doorkey.yaml).
extends: base/paper_minigrid.yaml
experiment: redbluedoors
env:
  name: redbluedoors
  size: 6
train:
  batch_size: 1024
ppo:
  learning_rate: 5e-5
  gae_lambda: 0.9
shaping:
  xi: {kind: adaptive, start: 0.25, end: 0.0, success_target: 0.9}
