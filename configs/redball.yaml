# RedBall (BabyAI-GoToRedBall-v0: 7 distractors) at the paper's horizon 300 for every MiniGrid
# task (BabyAI's own limit is 64 steps; `--set env.max_steps=0` gives it back), the paper's
# RedBall table row, and its 4 offline answers.
# xi: the table's single value, held while the task is not learned and falling as the success
# rate rises to 90% (the adaptive schedule, as configs/doorkey.yaml).
extends: base/paper_minigrid.yaml
experiment: redball
env:
  name: redball
  num_distractors: 7
train:
  batch_size: 512
ppo:
  learning_rate: 2e-4
  gae_lambda: 0.95
llm:
  offline_queries: 4
shaping:
  xi: {kind: adaptive, start: 0.2, end: 0.0, success_target: 0.9}
