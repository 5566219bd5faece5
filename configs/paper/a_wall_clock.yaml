# Appendix "wall-clock runtimes": PPO, MIRA offline and MIRA online on DoorKey with a teacher
# that takes 1.5 s per answer (a hosted model's typical latency), so the online questions' cost
# shows in `mira report`'s time_to_return and iteration_time and in scripts/plot's bars. The
# cache is off: the sweeps share one cache, which would answer from earlier runs at no cost.
sweep: a_wall_clock
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
# Measured before spike clipping became the paper configs' default (README, "Results"); pinned
# off so that this sweep reproduces those numbers.
set: {llm.latency_ms: 1500, llm.cache_mode: "off", ppo.grad_spike_clip: 0}
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: mira_offline}
  - {name: mira_online, set: {llm.online_budget: 20}}
