# DoorKey-5x5 with the Python reference's PPO settings (rl-starter-files / torch-ac), for a
# like-for-like check of learning speed: 16 envs x 128-step fragments, 4 epochs, minibatch 256,
# Adam lr 1e-3 (eps 1e-8), gamma 0.99, lambda 0.95, entropy 0.01, value coefficient 0.5, clip 0.2
# (surrogate and value), grad-norm 0.5, no KL penalty, no advantage normalisation, the 3-layer
# 2x2 CNN with 64-unit tanh heads and no direction input, and torch-ac's initialisation. Like
# the reference, which draws a fresh random level at every reset, it trains on a million levels
# rather than the paper's 64. The reference reaches mean return 0.9 at a median of 49,000 frames
# (README, "PPO: what we measured", for ours).
extends: base/common.yaml
experiment: doorkey5
method: ppo
threads: 2
env:
  name: doorkey
  size: 5
  obs: symbolic
  num_envs: 16
  train_levels: {count: 1000000, start: 1000000}
train:
  total_frames: 150000
  batch_size: 2048
  batch_mode: fragments
ppo:
  learning_rate: 0.001
  adam_eps: 1e-8
  minibatch_size: 256
  epochs: 4
  entropy_coef: 0.01
  gamma: 0.99
  gae_lambda: 0.95
  clip: 0.2
  value_coef: 0.5
  value_clip: 0.2
  kl_coef: 0.0
  max_grad_norm: 0.5
  normalize_advantages: false
model:
  conv_channels: [16, 32, 64]
  use_direction: false
  head_hidden: 64
  init: torch_ac
