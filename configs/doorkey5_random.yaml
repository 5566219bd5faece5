# DoorKey-5x5 with uniform random actions: a quick end-to-end check of the run folder and logs.
extends: base/common.yaml
experiment: doorkey5
method: random
env:
  name: doorkey
  size: 5
train:
  total_frames: 20000
  batch_size: 2048
