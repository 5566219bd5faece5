# Q5 on DoorKey-8x8. The paper asks Q5 on Distracted DoorKey, where in 1M frames only one run of
# five learns in any arm here (results/limited/q5_late_switch.md), so the arms cannot differ; on
# DoorKey MIRA learns in most runs, so the same late switch is measured where the policy and the
# memory have something to lose. 7 offline answers and 20 online questions with Q4's trigger
# settings (the defaults: questions at least 20 episodes apart, none once xi < 0.05); from 10% of
# training on, questions go to the unreliable teacher (wrong actions and hallucinated starts,
# with low token probabilities), screened or not. xi is adaptive (configs/doorkey.yaml), so the
# switch lies inside the guidance window for as long as the task is not learned. Spreading the
# questions out instead (llm.online_cooldown 60, llm.online_min_xi 0, as q5_late_switch.yaml)
# made the no-switch arm itself learn less (results/limited/q5_late_switch_doorkey.md).
sweep: q5_late_switch_doorkey
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
set:
  llm.online_budget: 20
  llm.switch_confident: false
variants:
  - {name: no_switch}
  - {name: switch_unscreened, set: {llm.switch_at: 0.1, llm.switch_screening: false}}
  - {name: switch_screened, set: {llm.switch_at: 0.1, llm.switch_screening: true}}
