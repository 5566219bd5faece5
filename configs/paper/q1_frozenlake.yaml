# Q1: FrozenLake-8x8 (slippery): PPO, MIRA with an offline prior, and MIRA online only (an
# empty memory graph that grows from online answers and the agent's own segments).
sweep: q1_frozenlake
base: ../frozenlake.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: mira_offline}
  - {name: mira_online, set: {llm.offline_queries: 0, llm.online_budget: 20}}
