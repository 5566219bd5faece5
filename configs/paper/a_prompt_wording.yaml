# Appendix "prompt wording": the FrozenLake offline question in the original wording and in a
# simpler one with the same task information (prompts/frozenlake.offline.simple.v1.txt).
sweep: a_prompt_wording
base: ../frozenlake.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: original}
  - {name: simple, set: {llm.offline_prompt: frozenlake.offline.simple.v1.txt}}
