# Q4: online query budgets 0 / 10 / 20 on DoorKey with the segmented prior (seven offline
# answers that start after the key, as the paper's best LLM gave), 3 seeds.
sweep: q4_online_budget
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 3
set:
  llm.profile: accurate_segmented
  llm.offline_queries: 7
  llm.online_cooldown: 10
grid:
  llm.online_budget: [0, 10, 20]
