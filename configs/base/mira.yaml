# MIRA's defaults (see the README, "MIRA"): eta ramps linearly from 0.5 to 1 over the first 40%
# of training, with xi <= delta * eta, delta = 0.9. Each env config sets its xi from the paper's
# tables. The prior graph comes from a handful of offline prompts (the paper's counts: DoorKey
# about 7, RedBall 4, FrozenLake 3) answered by the built-in simulated teacher (a simulation, not
# a language model; no network, no API key); segments are stored relative to their phase's
# target (memory.frame target), so those few answers guide every level.
#
# Choices the paper leaves open or where we differ from its defaults, each measured on
# DoorKey-8x8 with RGB observations (README, "MIRA: what we measured"):
# - memory.agent_segments completed: every completed subgoal phase of a finished episode is
#   offered to the graph (the paper: segments that "introduce a novel segment for a known
#   (sub)goal"), not only those of successful episodes; with the segmented prior (which starts
#   after the key) it is what guides the agent to the key on every level once it has found one.
# - shaping.sim_low 0 (the paper: 0.4): the lowest level gives credit for any action whose
#   direction is one turn off the stored one; in the earlier design (tail alignment) 0.4 kept
#   MIRA at return 0.00 on DoorKey and 0 learned. Not yet re-measured with unfold alignment,
#   where it applies only on stored cells.
# - shaping.order before_normalisation: U is scaled to the raw advantages, so it dominates the
#   batch exactly when the critic has nothing to say (Theorem 1's regime), and the shaped
#   advantages are normalised after; it learned faster than shaping after normalisation.
method: mira
llm:
  provider: simulated
  profile: accurate_segmented
  offline_queries: 7
memory:
  frame: target
  prune_window: 100
  delta_c: 0.1
  agent_segments: completed
  snapshot_every: 10
shaping:
  order: before_normalisation
  alignment: unfold
  sim_low: 0.0
  delta: 0.9
  adv_floor: 0.05
  eta: {kind: linear, start: 0.5, end: 1.0, begin_at: 0.0, end_at: 0.4}
  xi: {kind: linear, start: 0.25, end: 0.0, begin_at: 0.0, end_at: 0.4}
