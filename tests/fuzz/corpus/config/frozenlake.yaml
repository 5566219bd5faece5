# FrozenLake 8x8 (Gymnasium FrozenLake-v1 map 8x8, slippery, horizon 200), the paper's
# FrozenLake table row; the state index is one-hot encoded.
extends: base/common.yaml
experiment: frozenlake
env:
  name: frozenlake
  size: 8
  slippery: true
  max_steps: 200
  obs: index
  train_levels: {count: 1, start: 0}
train:
  batch_mode: complete_episodes
  batch_size: 512
  total_frames: 1000000
ppo:
  learning_rate: 1e-4
  minibatch_size: 64
  epochs: 4
  entropy_coef: 0.01
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.3
  value_coef: 1.0
  kl_coef: 0.2
  kl_target: 0.01
# xi 0.9 (the paper's row) needs eta near 1 from the start: xi <= delta * eta.
shaping:
  delta: 0.95
  eta: {start: 0.95, end: 1.0}
  xi: {start: 0.9}
