# Q2: lavacrossing: PPO, hierarchical RL over the LLM's options, LLM4Teach and MIRA.
sweep: q2_lavacrossing
base: ../lavacrossing.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: llm4teach, set: {method: llm4teach}}
  - {name: mira}
