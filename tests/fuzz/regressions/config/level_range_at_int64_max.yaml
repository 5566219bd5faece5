extends: base/common.yaml
experiment: big
method: ppo
env:
  name: doorkey
  train_levels: "9223372036854775806-9223372036854775807"
