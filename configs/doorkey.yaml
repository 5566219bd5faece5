# DoorKey-8x8 (MiniGrid-DoorKey-8x8-v0 with the paper's 300-step horizon).
# Until PPO lands this runs the uniform random policy: the floor every method must beat.
extends: base/common.yaml
experiment: doorkey
method: random
env:
  name: doorkey
  size: 8
  max_steps: 300
train:
  total_frames: 200000
  batch_size: 1024
