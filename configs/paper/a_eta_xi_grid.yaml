# Appendix "early advantage dynamics": constant eta and xi over a grid on DoorKey (xi <= delta *
# eta is checked for every pair; delta 0.95 admits them all), to see when the critic's advantage
# starts to matter (the iteration where return curves diverge).
sweep: a_eta_xi_grid
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
# Measured before spike clipping became the paper configs' default (README, "Results"); pinned
# off so that this sweep reproduces those numbers.
set:
  ppo.grad_spike_clip: 0
  shaping.delta: 0.95
  shaping.eta: {kind: constant, start: 0.5}
  shaping.xi: {kind: constant}
grid:
  shaping.xi.start: [0.0, 0.1, 0.25, 0.45]
