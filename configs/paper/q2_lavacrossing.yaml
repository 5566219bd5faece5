# Q2: lavacrossing: PPO, hierarchical RL over the LLM's options, LLM4Teach and MIRA;
# and PPO and MIRA with the gradient norm clipped at 0.5 (`ppo.max_grad_norm`) in place of the
# paper configs' spike clipping (`ppo.grad_spike_clip`), the ablation for the late falls of nearly
# deterministic policies (results/README.md, "Spike clipping").
sweep: q2_lavacrossing
base: ../lavacrossing.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: llm4teach, set: {method: llm4teach}}
  - {name: mira}
  - {name: ppo_clip, set: {method: ppo, ppo.max_grad_norm: 0.5, ppo.grad_spike_clip: 0}}
  - {name: mira_clip, set: {ppo.max_grad_norm: 0.5, ppo.grad_spike_clip: 0}}
