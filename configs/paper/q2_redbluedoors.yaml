# Q2: redbluedoors: PPO, hierarchical RL over the LLM's options, LLM4Teach and MIRA;
# and PPO and MIRA with the gradient norm clipped at 0.5 (`ppo.max_grad_norm`, the paper configs
# follow RLlib and clip nothing), the ablation for the late falls of nearly deterministic policies.
sweep: q2_redbluedoors
base: ../redbluedoors.yaml
runs_root: runs/paper
seeds: 5
variants:
  - {name: ppo, set: {method: ppo}}
  - {name: hrl, set: {method: hrl, llm.offline_queries: 7}}
  - {name: llm4teach, set: {method: llm4teach}}
  - {name: mira}
  - {name: ppo_clip, set: {method: ppo, ppo.max_grad_norm: 0.5}}
  - {name: mira_clip, set: {ppo.max_grad_norm: 0.5}}
