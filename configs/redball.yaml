# RedBall (BabyAI-GoToRedBall-v0: 7 distractors; BabyAI's own 64-step limit applies, as it is
# below the paper's 300), the paper's RedBall table row.
extends: base/paper_minigrid.yaml
experiment: redball
env:
  name: redball
  num_dists: 7
  max_steps: 0
train:
  batch_size: 512
ppo:
  learning_rate: 2e-4
  gae_lambda: 0.95
shaping:
  xi: {start: 0.2}
