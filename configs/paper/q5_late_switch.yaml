# Q5: a late switch to an unreliable teacher. MIRA on Distracted DoorKey with online questions
# (7 offline answers, budget 20); from 15% of training on, online questions go to the unreliable
# teacher (wrong actions and hallucinated starts, unconfident), with screening off for that phase
# as in the paper, against no switch and a screened switch. The switch lies inside the guidance
# window (xi ends at 40% of training; a situation injection fades by its own half-life), so the
# answers asked after it can matter: with the switch at 30% only 2 questions per run fell
# between it and xi's end and the three variants came out bit-identical.
sweep: q5_late_switch
base: ../distracted_doorkey.yaml
runs_root: runs/paper
seeds: 5
# Measured before spike clipping became the paper configs' default (README, "Results"); pinned
# off so that this sweep reproduces those numbers.
set:
  ppo.grad_spike_clip: 0
  llm.online_budget: 20
  # Spread over the run (episodes between questions), so questions remain after the switch.
  llm.online_cooldown: 60
  llm.online_min_xi: 0.0
  # The unreliable teacher's wrong parts come with low token probabilities, as the paper's
  # unreliable answers: with confident ones (llm.confident's default) token screening let every
  # one of them through and the screened and unscreened switches differed only in c.
  llm.switch_confident: false
variants:
  - {name: no_switch}
  - {name: switch_unscreened, set: {llm.switch_at: 0.15, llm.switch_screening: false}}
  - {name: switch_screened, set: {llm.switch_at: 0.15, llm.switch_screening: true}}
