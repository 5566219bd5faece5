# Distracted DoorKey (DoorKey-8x8 plus 4 balls and boxes; see the README), DoorKey's table row.
# xi as in configs/doorkey.yaml: it starts at the table's 0.25 and falls as the success rate
# rises to 90% (the adaptive schedule); the table's step schedule (0.25, 0.15, 0 at 20% and 40%
# of training) ended the guidance at 400k frames, before the agent had learned (README, "MIRA:
# what we measured"); `--set shaping.xi.kind=step --set 'shaping.xi.values=[0.25, 0.15, 0.0]'
# --set 'shaping.xi.boundaries=[0.2, 0.4]'` gives it back.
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
  xi: {kind: adaptive, start: 0.25, end: 0.0, success_target: 0.9}
