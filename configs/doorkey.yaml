# DoorKey (MiniGrid-DoorKey-8x8-v0, horizon 300), the paper's Table "Hyperparameters of DoorKey",
# with MIRA on 7 offline answers in the style the paper found best (segments that start after the
# key pickup: `llm.profile accurate_segmented`; `full` gives whole trajectories). xi starts at the
# table's 0.25 and falls as the success rate rises to 90% (the adaptive schedule): guidance lasts
# as long as the task is not learned, however long that takes, and is gone once it is. The
# table's step schedule (0.25, 0.15, 0 at 20% and 40% of training) ends the guidance at 400k
# frames whether or not the agent has learned by then (README, "MIRA: what we measured").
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
  xi: {kind: adaptive, start: 0.25, end: 0.0, success_target: 0.9}
