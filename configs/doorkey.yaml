# DoorKey (MiniGrid-DoorKey-8x8-v0, horizon 300), the paper's Table "Hyperparameters of DoorKey":
# MIRA with xi 0.25 then 0.15 (a step schedule, 0 after 40% of training) and the simulated
# teacher's offline answers (base/mira.yaml; `--set llm.profile=accurate_segmented` gives
# segments that start after the key pickup, as the paper's best offline answer did).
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
shaping:
  xi: {kind: step, values: [0.25, 0.15, 0.0], boundaries: [0.2, 0.4]}
