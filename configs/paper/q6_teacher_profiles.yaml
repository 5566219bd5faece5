# Q6: what kind of LLM answers help: the simulated teacher's profiles on DoorKey (segments
# after the key as the paper's best model gave, whole trajectories, wasteful ones, and an
# unreliable teacher with unconfident errors), screening on.
sweep: q6_teacher_profiles
base: ../doorkey.yaml
runs_root: runs/paper
seeds: 5
grid:
  llm.profile: [accurate_segmented, full, wasteful, unreliable]
set:
  llm.confident: false
