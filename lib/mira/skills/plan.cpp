#include "mira/skills/plan.h"

#include <memory>

#include "mira/core/blob.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"

namespace mira::skills {

namespace {

uint8_t TypeOf(env::Entity e) {
  switch (e) {
    case env::Entity::kKey: return env::kKey;
    case env::Entity::kDoor: return env::kDoor;
    case env::Entity::kBall: return env::kBall;
    case env::Entity::kBox: return env::kBox;
    case env::Entity::kGoal: return env::kGoal;
    default: return 0;
  }
}

// The skill that completes a subgoal phase; nullopt for phases another skill includes (walking
// to what is then picked up or opened).
std::optional<Skill> SkillFor(const env::Subgoal& s, bool last) {
  if (s.entity == env::Entity::kGoal) return Skill{SkillKind::kGoToGoal, env::kGoal, -1};
  switch (s.phase) {
    case env::Phase::kPickup: return Skill{SkillKind::kPickup, TypeOf(s.entity), s.colour};
    case env::Phase::kDrop: return Skill{SkillKind::kDrop, TypeOf(s.entity), s.colour};
    case env::Phase::kToggle: return Skill{SkillKind::kOpen, env::kDoor, s.colour};
    case env::Phase::kReach: return Skill{SkillKind::kGoTo, TypeOf(s.entity), s.colour};
    case env::Phase::kNavigate:
      if (last) return Skill{SkillKind::kGoTo, TypeOf(s.entity), s.colour};
      return std::nullopt;
    case env::Phase::kAvoid: return std::nullopt;
  }
  return std::nullopt;
}

}  // namespace

std::string PlanText(const Plan& plan) {
  std::string out;
  for (size_t i = 0; i < plan.size(); ++i) {
    if (i) out += "; ";
    out += std::to_string(i + 1) + ". " + SkillText(plan[i]);
  }
  return out;
}

Plan ShortestPlan(const env::MiniGridEnv& env) {
  const std::vector<env::PlannedStep> steps = env::PlayPlan(env, env.MaxSteps());
  // PlayPlan stops where a subgoal cannot be reached: what it played then solves nothing.
  std::unique_ptr<env::Env> copy = env.Clone();
  bool solved = false;
  for (const env::PlannedStep& step : steps) {
    const env::StepResult r = copy->Step(step.action);
    solved = env::IsSuccess(r.terminated, r.reward);
  }
  if (!solved) return {};
  Plan plan;
  for (size_t i = 0; i < steps.size(); ++i) {
    const bool last = i + 1 == steps.size();
    if (!last && steps[i + 1].subgoal == steps[i].subgoal) continue;  // the phase goes on
    auto skill = SkillFor(steps[i].subgoal, last);
    // Name the object's colour, as the level shows it, where the task's subgoal does not.
    const env::Pos t = steps[i].subgoal.target;
    if (skill && skill->colour < 0 && skill->type != env::kGoal && env.Core().InGrid(t.x, t.y) &&
        env.CellAt(t.x, t.y).type == skill->type) {
      skill->colour = env.CellAt(t.x, t.y).colour;
    }
    if (skill && (plan.empty() || !(plan.back() == *skill))) plan.push_back(*skill);
  }
  return plan;
}

namespace {

// Why `s` cannot start (Skill::CanStart is false), in words.
std::string CannotStart(const Skill& s, const env::MiniGridEnv& e) {
  const std::string colour = s.colour >= 0 ? std::string(env::ColourName(s.colour)) + " " : "";
  switch (s.kind) {
    case SkillKind::kDrop: return "the agent carries nothing to drop";
    case SkillKind::kGoToGoal: return "the level has no goal";
    case SkillKind::kOpen: {
      const env::GridCore& g = e.Core();
      for (int y = 0; y < g.height; ++y) {
        for (int x = 0; x < g.width; ++x) {
          const env::Cell& c = g.At(x, y);
          if (c.type == env::kDoor && (s.colour < 0 || c.colour == s.colour)) {
            return "the " + colour + "door is locked and the agent does not carry its key";
          }
        }
      }
      return "the level has no " + colour + "door";
    }
    default: {
      const std::string text = SkillText(s);
      return "the level has no " + text.substr(text.find(" the ") + 5);
    }
  }
}

}  // namespace

Verdict VerifyPlan(const env::MiniGridEnv& start, const Plan& plan, int step_cap) {
  std::unique_ptr<env::Env> copy = start.Clone();
  auto& e = static_cast<env::MiniGridEnv&>(*copy);
  WorldModel world;
  world.Observe(e, true);
  Verdict v;
  bool success = false;
  for (size_t i = 0; i < plan.size() && !e.Done(); ++i) {
    const Skill& s = plan[i];
    if (!s.CanStart(e, world)) {
      v.failed_step = static_cast<int>(i);
      v.why = CannotStart(s, e);
      return v;
    }
    SkillRunner runner;
    runner.Start(s, world, step_cap);
    while (!e.Done()) {
      const SkillStep step = runner.Step(e, world);
      if (step.status == SkillStatus::kDone) break;
      if (step.status == SkillStatus::kFailed) {
        v.failed_step = static_cast<int>(i);
        v.why = step.why;
        return v;
      }
      const env::StepResult r = e.Step(step.action);
      success = env::IsSuccess(r.terminated, r.reward);
      ++v.actions;
      world.Observe(e, true);
    }
  }
  if (!success) {
    v.failed_step = static_cast<int>(plan.size());
    v.why = e.Done() ? "the episode ends without success (the step limit, or lava)"
                     : "after the last step the task is not done: " +
                           env::SubgoalText(env::CurrentSubgoal(e)) + " remains";
    return v;
  }
  v.ok = true;
  return v;
}

std::string Feedback(const Plan& plan, const Verdict& verdict) {
  if (verdict.ok) return "";
  if (verdict.failed_step >= static_cast<int>(plan.size())) {
    return "The plan does not finish the task: " + verdict.why + ".";
  }
  return "Step " + std::to_string(verdict.failed_step + 1) + " ('" +
         SkillText(plan[verdict.failed_step]) + "') fails: " + verdict.why + ".";
}

void PlanExecutor::Start(Plan plan, const WorldModel& world, int step_cap) {
  plan_ = std::move(plan);
  next_ = 0;
  step_cap_ = step_cap;
  if (!plan_.empty()) runner_.Start(plan_.front(), world, step_cap_);
}

SkillStep PlanExecutor::Step(const env::MiniGridEnv& env, const WorldModel& world) {
  while (Active()) {
    const SkillStep step = runner_.Step(env, world);
    if (step.status == SkillStatus::kRunning) return step;
    if (step.status == SkillStatus::kFailed) return step;
    if (++next_ < static_cast<int>(plan_.size())) runner_.Start(plan_[next_], world, step_cap_);
  }
  return {SkillStatus::kDone, -1, ""};
}

void SavePlan(const Plan& plan, core::BlobWriter& w) {
  w.U32(static_cast<uint32_t>(plan.size()));
  for (const Skill& s : plan) {
    w.U8(static_cast<uint8_t>(s.kind));
    w.U8(s.type);
    w.I32(s.colour);
  }
}

Plan LoadPlan(core::BlobReader& in) {
  const uint32_t n = in.U32();
  if (n > kMaxPlanSteps) in.Fail("a plan of implausible length");
  Plan plan(n);
  for (Skill& s : plan) {
    const uint8_t kind = in.U8();
    if (kind > static_cast<uint8_t>(SkillKind::kGoToGoal)) in.Fail("unknown skill kind");
    s.kind = static_cast<SkillKind>(kind);
    s.type = in.U8();
    s.colour = in.I32();
    if (s.colour < -1 || s.colour >= env::kNumColours) in.Fail("skill colour out of range");
  }
  return plan;
}

void PlanExecutor::Save(core::BlobWriter& w) const {
  SavePlan(plan_, w);
  w.I32(next_);
  w.I32(step_cap_);
  SavePlan({runner_.Current()}, w);
  w.I32(runner_.Steps());
  w.I32(runner_.MaxSteps());
  w.I32(runner_.ObjectsAtStart());
}

void PlanExecutor::Load(core::BlobReader& in) {
  Plan plan = LoadPlan(in);
  const int next = in.I32();
  const int cap = in.I32();
  const Plan current = LoadPlan(in);
  const int steps = in.I32();
  const int max_steps = in.I32();
  const int objects = in.I32();
  if (next < 0 || next > static_cast<int>(plan.size()) || current.size() != 1 || steps < 0) {
    in.Fail("inconsistent plan executor state");
  }
  plan_ = std::move(plan);
  next_ = next;
  step_cap_ = cap;
  runner_.Restore(current.front(), max_steps, steps, objects);
}

void PlanProgress::Update(const env::MiniGridEnv& env) {
  if (plan_ == nullptr) return;
  while (done_ < static_cast<int>(plan_->size())) {
    const Skill& s = (*plan_)[done_];
    if (s.kind != SkillKind::kExplore && !SkillDone(s, env)) break;
    ++done_;
  }
}

double PlanProgress::Potential() const {
  if (plan_ == nullptr || plan_->empty()) return 0.0;
  return static_cast<double>(done_) / static_cast<double>(plan_->size());
}

}  // namespace mira::skills
