# Q2: redball: PPO, hierarchical RL over the LLM's options, and MIRA.
sweep: q2_redball
base: ../redball.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: mira}
