extends: base/common.yaml
experiment: big
method: ppo
env:
  name: doorkey
  train_levels: {count: 1000000000000, start: 0}
