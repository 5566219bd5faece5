# Q2: redbluedoors: PPO, hierarchical RL over the LLM's options, and MIRA.
sweep: q2_redbluedoors
base: ../redbluedoors.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: mira}
