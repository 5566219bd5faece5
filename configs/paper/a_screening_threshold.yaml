# Appendix "LLM Confidence Settings": k = 4 samples without token log-probabilities and the
# agreement threshold tau at 2/4, 3/4 and 1, with the unreliable teacher (unconfident errors),
# against no screening at all.
sweep: a_screening_threshold
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 3
set:
  llm.profile: unreliable
  llm.confident: false
  llm.logprobs: "off"
  llm.samples: 4
variants:
  - {name: no_screening, set: {llm.screening: false}}
  - {name: tau-0.5, set: {llm.agreement: 0.5}}
  - {name: tau-0.75, set: {llm.agreement: 0.75}}
  - {name: tau-1, set: {llm.agreement: 1.0}}
