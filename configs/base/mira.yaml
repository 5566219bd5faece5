# MIRA's defaults (see the README, "MIRA"): eta ramps linearly from 0.5 to 1 and xi anneals to 0
# over the first 40% of training, with xi <= delta * eta, delta = 0.9. Each env config sets its
# xi from the paper's tables. The prior graph comes from offline prompts answered by the
# built-in simulated teacher (a simulation, not a language model; no network, no API key).
#
# Three choices here differ from the schema's defaults, which follow the paper's text; all were
# measured on DoorKey-8x8 with RGB observations (README, "MIRA: what we measured"):
# - llm.profile full: whole trajectories from the start. The paper found segments that start
#   after the key best with its LLMs; here the agent rarely reaches the key on its own, so a
#   prior that starts there leaves the utility at zero on almost every step (0.1-0.4% of steps),
#   while whole trajectories guide the hard part.
# - shaping.sim_low 0: the Similarity Score's lowest level (0.4 for directions within one turn,
#   whatever the cell and action) rewards every action near any stored segment alike; it made
#   MIRA fail where PPO fails (return 0.00 at 1M frames), while 0 learns (0.74).
# - shaping.order before_normalisation: U is scaled to the raw advantages, so it dominates the
#   batch exactly when the critic has nothing to say (Theorem 1's regime), and the shaped
#   advantages are normalised after; it learned faster than shaping after normalisation.
method: mira
llm:
  provider: simulated
  profile: full
  offline_queries: 64
memory:
  prune_window: 100
  delta_c: 0.1
  agent_segments: successful
  snapshot_every: 10
shaping:
  order: before_normalisation
  sim_low: 0.0
  delta: 0.9
  adv_floor: 0.05
  eta: {kind: linear, start: 0.5, end: 1.0, begin_at: 0.0, end_at: 0.4}
  xi: {kind: linear, start: 0.25, end: 0.0, begin_at: 0.0, end_at: 0.4}
