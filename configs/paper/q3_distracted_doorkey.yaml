# Q3: Distracted DoorKey: MIRA (offline prior; and with online budgets 10 and 20 for return per
# query), LLM4Teach, LLM-RS, Sole LLM, HRL and PPO, every LLM query counted the same way; and PPO
# and MIRA with the gradient norm clipped at 0.5 (`ppo.max_grad_norm`) in place of the paper
# configs' spike clipping (`ppo.grad_spike_clip`), the ablation for late falls.
sweep: q3_distracted_doorkey
base: ../distracted_doorkey.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: mira}
  - {name: mira_online10, set: {llm.offline_queries: 7, llm.profile: accurate_segmented, llm.online_budget: 10, llm.online_cooldown: 10}}
  - {name: mira_online20, set: {llm.offline_queries: 7, llm.profile: accurate_segmented, llm.online_budget: 20, llm.online_cooldown: 10}}
  - {name: llm4teach, set: {method: llm4teach}}
  - {name: llm_rs, set: {method: llm_rs}}
  - {name: sole_llm, set: {method: sole_llm, train.total_frames: 100000}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: ppo, set: {method: ppo}}
  - {name: ppo_clip, set: {method: ppo, ppo.max_grad_norm: 0.5, ppo.grad_spike_clip: 0}}
  - {name: mira_clip, set: {ppo.max_grad_norm: 0.5, ppo.grad_spike_clip: 0}}
