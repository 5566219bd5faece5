# The MIRA paper's MiniGrid setup: RGB agent view (56x56x3), horizon 300 (which also sets
# MiniGrid's reward scale), RLlib PPOConfig defaults where the paper's tables are silent
# (clip 0.3, value coefficient 1.0, adaptive KL penalty 0.2 towards 0.01, no gradient clipping),
# complete-episode batches. Each env config adds its table row, xi included.
# One addition to RLlib's PPO: an iteration's epochs stop once a minibatch's KL passes 0.05
# (ppo.kl_stop). Without it, DoorKey-8x8 policies that had learned the task and become nearly
# deterministic took single updates of KL 0.3-3.3, and 2 of 10 MIRA runs collapsed to return 0
# near the end; with it none did. PPO's KL stays below 0.03 there: 9 of its 10 runs were
# unchanged (results/README.md, "Late collapses").
# And one more: a minibatch's gradient norm is cut to 3 times the median of the last 100
# (ppo.grad_spike_clip). Without it, runs that had learned RedBall and LavaCrossing fell back
# after single gradient spikes (MIRA 7 of 15 runs, PPO 2 of 15; with it MIRA 1 of 15, which
# recovered within 6 iterations, PPO none), and a fixed clip at 0.5 that also stopped them slowed
# the tasks still being learned (results/README.md, "Spike clipping").
extends: [common.yaml, mira.yaml]
env:
  obs: rgb
  max_steps: 300
train:
  batch_mode: complete_episodes
  total_frames: 1000000
  checkpoint_every: 10
ppo:
  minibatch_size: 64
  epochs: 4
  entropy_coef: 0.01
  gamma: 0.99
  clip: 0.3
  value_coef: 1.0
  kl_coef: 0.2
  kl_target: 0.01
  kl_stop: 0.05
  max_grad_norm: 0.0
  grad_spike_clip: 3.0
