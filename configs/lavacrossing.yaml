# LavaCrossing (MiniGrid-LavaCrossingS9N1-v0, horizon 300), the paper's LavaCrossing table row.
# xi: the table's 0.3, falling linearly to 0 at 40% of training (configs/base/mira.yaml). The
# adaptive schedule (held while the task is not learned, as DoorKey) was worse here: seeds 0-4
# ended at training return 0.796 +- 0.245 (3 of 5 at 100% success) against 0.953 +- 0.004 (5 of
# 5) with this one (README, "MIRA: what we measured"); `--set shaping.xi.kind=adaptive --set
# shaping.xi.success_target=0.9` gives it.
extends: base/paper_minigrid.yaml
experiment: lavacrossing
env:
  name: lavacrossing
  size: 9
  rivers: 1
train:
  batch_size: 1024
ppo:
  learning_rate: 2.5e-4
  gae_lambda: 0.95
shaping:
  xi: {start: 0.3}
