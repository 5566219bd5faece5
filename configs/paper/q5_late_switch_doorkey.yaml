# Q5 on DoorKey-8x8. The paper asks Q5 on Distracted DoorKey, where in 1M frames only one run of
# five learns in any arm here (results/limited/q5_late_switch.md), so the arms cannot differ; on
# DoorKey MIRA learns in most runs, so the same late switch is measured where the policy and the
# memory have something to lose. 7 offline answers and 20 online questions with Q4's trigger
# settings (the defaults: questions at least 20 episodes apart, none once xi < 0.05); from 10% of
# training on, questions go to the unreliable teacher (wrong answers with low token
# probabilities), screened or not. xi is adaptive (configs/doorkey.yaml), so the switch lies
# inside the guidance window for as long as the task is not learned. Spreading the questions out
# instead (llm.online_cooldown 60, llm.online_min_xi 0, as q5_late_switch.yaml) made the no-switch
# arm itself learn less (results/limited/q5_late_switch_doorkey.md).
# The unreliable profile gets one online answer in five wrong: 1-3 of a run's 7-14 late answers,
# too few to cost anything (results/README.md). The *_wrong60 arms make the late teacher wrong
# in three answers of five (a model that has lost the task, as the paper's Gemini answer was).
sweep: q5_late_switch_doorkey
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
# Measured before spike clipping became the paper configs' default (README, "Results"); pinned
# off so that this sweep reproduces those numbers.
set:
  ppo.grad_spike_clip: 0
  llm.online_budget: 20
  llm.switch_confident: false
variants:
  - {name: no_switch}
  - {name: switch_unscreened, set: {llm.switch_at: 0.1, llm.switch_screening: false}}
  - {name: switch_screened, set: {llm.switch_at: 0.1, llm.switch_screening: true}}
  - {name: switch_unscreened_wrong60, set: {llm.switch_at: 0.1, llm.switch_screening: false, llm.switch_wrong_action_rate: 0.6}}
  - {name: switch_screened_wrong60, set: {llm.switch_at: 0.1, llm.switch_screening: true, llm.switch_wrong_action_rate: 0.6}}
