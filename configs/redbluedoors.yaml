# RedBlueDoors (MiniGrid-RedBlueDoors-6x6-v0, horizon 300), the paper's RedBlueDoor table row.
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
  xi: {start: 0.25}
