# Q4: online query budgets 0 / 10 / 20 on DoorKey with the same offline prior (seven answers that
# start after the key, as the paper's best LLM gave: configs/doorkey.yaml), 5 seeds. The
# per-stage trigger asks where episodes get stuck (mostly: finding the key, which the prior does
# not cover), at most every 20 episodes.
sweep: q4_online_budget
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
grid:
  llm.online_budget: [0, 10, 20]
