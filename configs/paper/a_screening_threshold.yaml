# Appendix "LLM Confidence Settings": k = 4 samples without token log-probabilities and the
# agreement threshold tau at 2/4, 3/4 and 1, against no screening at all. The teacher gives
# whole trajectories (profile full) with unconfident errors at a rate where about half of the
# samples are wrong (2% of actions, 10% of starts): with the unreliable profile's rates (20%,
# 30%) nearly no sample was right, so every threshold refused every answer alike.
sweep: a_screening_threshold
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
# Measured before spike clipping became the paper configs' default (README, "Results"); pinned
# off so that this sweep reproduces those numbers.
set:
  ppo.grad_spike_clip: 0
  llm.profile: full
  llm.wrong_action_rate: 0.02
  llm.hallucination_rate: 0.1
  llm.confident: false
  llm.logprobs: "off"
  llm.samples: 4
variants:
  - {name: no_screening, set: {llm.screening: false}}
  - {name: tau-0.5, set: {llm.agreement: 0.5}}
  - {name: tau-0.75, set: {llm.agreement: 0.75}}
  - {name: tau-1, set: {llm.agreement: 1.0}}
