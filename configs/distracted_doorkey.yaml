# Distracted DoorKey (DoorKey-8x8 plus 4 balls and boxes; see the README), DoorKey's table row.
extends: base/paper_minigrid.yaml
experiment: distracted_doorkey
env:
  name: distracted_doorkey
  size: 8
  num_distractors: 4
train:
  batch_size: 1024
ppo:
  learning_rate: 2.5e-4
  gae_lambda: 0.95
shaping:
  xi: {kind: step, values: [0.25, 0.15, 0.0], boundaries: [0.2, 0.4]}
