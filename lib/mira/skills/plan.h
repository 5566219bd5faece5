// High-level plans over skills: what LLM-RS verifies and turns into a potential, what Sole-LLM
// executes, and what the shortest solution of a level looks like in skills.
#pragma once

#include <string>
#include <vector>

#include "mira/core/blob.h"
#include "mira/env/minigrid.h"
#include "mira/skills/skills.h"

namespace mira::skills {

using Plan = std::vector<Skill>;

inline constexpr size_t kMaxPlanSteps = 32;  // longer plans are refused (answers, checkpoints)

// A plan in a checkpoint blob, and back (LoadPlan fails the reader on a bad plan).
void SavePlan(const Plan& plan, core::BlobWriter& w);
Plan LoadPlan(core::BlobReader& in);

// "1. pick up the yellow key; 2. open the yellow door; 3. go to the goal".
std::string PlanText(const Plan& plan);

// The env's own shortest solution of the level `env` is on, as skills (the subgoal phases of
// env::PlayPlan: pick up / drop / open / go to the goal, or go to the object that ends the
// episode); empty when the env cannot be solved from here.
Plan ShortestPlan(const env::MiniGridEnv& env);

// What verifying a plan found.
struct Verdict {
  bool ok = false;
  int failed_step = -1;  // 0-based index of the first step that failed (plan.size(): the plan
                         // ran out before the level was solved)
  std::string why;       // the failure, in words, as fed back to the LLM
  int actions = 0;       // actions the execution took
};

// Executes `plan` with the skills from `env`'s current state on a copy, with full
// observability (the verifier of LLM-RS: a symbolic simulator checking each step's
// preconditions): ok when every step starts and finishes and the episode ends in success.
// `step_cap`: actions allowed per step.
Verdict VerifyPlan(const env::MiniGridEnv& env, const Plan& plan, int step_cap);

// The verifier's feedback for the LLM: which step failed and why.
std::string Feedback(const Plan& plan, const Verdict& verdict);

// Executes a plan step by step in one env (Sole-LLM).
class PlanExecutor {
 public:
  void Start(Plan plan, const WorldModel& world, int step_cap);
  // The next action; nullopt when the plan is finished (Finished()) or a step failed (Failed()).
  SkillStep Step(const env::MiniGridEnv& env, const WorldModel& world);
  bool Active() const { return next_ < static_cast<int>(plan_.size()); }
  int CurrentStep() const { return next_; }
  const Plan& GetPlan() const { return plan_; }
  // Everything to continue exactly (checkpoints).
  void Save(core::BlobWriter& w) const;
  void Load(core::BlobReader& in);

 private:
  Plan plan_;
  int next_ = 0;
  int step_cap_ = 0;
  SkillRunner runner_;
};

// Progress along a plan for potential-based shaping (LLM-RS): the number of leading steps whose
// effect has held, in order; Φ = Progress / plan size.
class PlanProgress {
 public:
  // Follows `plan` (which must outlive this), with its first `done` steps already done.
  void Start(const Plan* plan, int done = 0) { plan_ = plan, done_ = done; }
  // Advances over every next step whose effect holds now (SkillDone); explore steps have no
  // effect of their own and are passed over.
  void Update(const env::MiniGridEnv& env);
  int Done() const { return done_; }
  double Potential() const;

 private:
  const Plan* plan_ = nullptr;
  int done_ = 0;
};

}  // namespace mira::skills
