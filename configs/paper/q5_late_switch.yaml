# Q5: a late switch to an unreliable teacher. MIRA on Distracted DoorKey with online questions
# (7 offline answers, budget 20); from 30% of training on, online questions go to the
# unreliable teacher (wrong actions and hallucinated starts, unconfident), with screening off
# for that phase as in the paper, against no switch and a screened switch.
sweep: q5_late_switch
base: ../distracted_doorkey.yaml
runs_root: runs/paper
seeds: 3
set:
  llm.offline_queries: 7
  llm.online_budget: 20
  # Spread over the run (episodes between questions), so questions remain after the switch:
  # with 10, the trigger spent all 20 in the first 7% of training and the switch changed nothing.
  llm.online_cooldown: 150
  llm.online_min_xi: 0.0
variants:
  - {name: no_switch}
  - {name: switch_unscreened, set: {llm.switch_at: 0.3, llm.switch_screening: false}}
  - {name: switch_screened, set: {llm.switch_at: 0.3, llm.switch_screening: true}}
