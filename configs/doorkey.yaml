# DoorKey (MiniGrid-DoorKey-8x8-v0, horizon 300), the paper's Table "Hyperparameters of DoorKey".
# Until the memory graph lands this runs the paper's PPO baseline.
extends: base/paper_minigrid.yaml
experiment: doorkey
env:
  name: doorkey
  size: 8
train:
  batch_size: 1024
ppo:
  learning_rate: 2.5e-4
  gae_lambda: 0.95
