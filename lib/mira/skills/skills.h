// Scripted option policies for MiniGrid levels (the baselines' skills): explore, go to an object,
// pick up, drop, open a door, go to the goal. A skill acts on what the agent knows of its level
// (a WorldModel: the cells it has seen this episode, or the whole grid under full observability),
// never on cells it has not seen, and walks shortest paths over the known cells.
//
// Each skill has an initiation condition (Skill::CanStart: the object it needs is known, a
// locked door's key is held) and a termination condition (SkillRunner reports kDone when the
// skill's effect holds, kFailed when it cannot go on: target unknown or unreachable, the step
// cap reached, nothing left to explore).
#pragma once

#include <bitset>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "mira/env/minigrid.h"

namespace mira::skills {

// What the agent knows of its level.
class WorldModel {
 public:
  // Forgets everything (a new episode).
  void Reset();
  // Adds what the agent of `env` sees now: its 7x7 view (MiniGrid's visibility), or the whole
  // grid when `full`. Cells it saw before keep their last seen content.
  void Observe(const env::MiniGridEnv& env, bool full);
  bool Seen(int x, int y) const { return seen_[env::GridCore::Index(x, y)]; }
  // The cell as last seen (a grey wall where never seen).
  const env::Cell& At(int x, int y) const { return cells_[env::GridCore::Index(x, y)]; }
  // `env`'s grid as the agent knows it: seen cells as last seen, every other cell a wall; the
  // agent's pose and carried object are the env's.
  env::GridCore Known(const env::MiniGridEnv& env) const;
  // Known objects of interest (doors, keys, balls, boxes, goals).
  int ObjectsKnown() const { return objects_; }
  // As bytes (checkpoints), and back; Load throws std::invalid_argument on a wrong size.
  std::string Save() const;
  void Load(std::string_view bytes);

 private:
  void Set(int index, const env::Cell& cell);
  std::bitset<env::kGridCells> seen_;
  std::vector<env::Cell> cells_ = std::vector<env::Cell>(env::kGridCells, env::kGreyWall);
  int objects_ = 0;
};

// What the agent of `env` has seen this episode and holds, in words, as LLM4Teach's abstraction of
// the observation (objects once each, in a fixed order, door states named; positions left out):
//   Seen so far: a locked yellow door; a yellow key; the green goal.
//   Carrying: nothing.
//   Mission: use the key to open the door and then get to the goal.
std::string DescribeKnown(const WorldModel& world, const env::MiniGridEnv& env);

enum class SkillKind : uint8_t { kExplore, kGoTo, kPickup, kDrop, kOpen, kGoToGoal };

// A skill with its object: type 0 and colour -1 mean "any".
struct Skill {
  SkillKind kind = SkillKind::kExplore;
  uint8_t type = 0;  // env::ObjectType (kGoTo, kPickup, kDrop); kDoor for kOpen
  int colour = -1;   // env::Colour, or -1
  bool operator==(const Skill&) const = default;
  // True when the skill can start for the agent of `env` knowing `world`: its object is known
  // (explore: always), a matching known door is unlocked or its key is carried (open), something
  // is carried (drop).
  bool CanStart(const env::MiniGridEnv& env, const WorldModel& world) const;
};

// The skill in words: "explore", "go to the red ball", "pick up the yellow key", "drop the
// purple box", "open the yellow door", "go to the goal" (colours left out where any).
std::string SkillText(const Skill& s);
// Reads a skill back from words, with synonyms ("get the key", "unlock the door", "toggle the
// red door", "reach the goal", "search the room"); nullopt with the reason when it is none.
std::optional<Skill> ParseSkill(std::string_view text, std::string* why);
// The same skill with no colour.
Skill WithoutColour(Skill s);

enum class SkillStatus : uint8_t { kRunning, kDone, kFailed };

// What a skill does next.
struct SkillStep {
  SkillStatus status = SkillStatus::kRunning;
  int action = -1;  // with kRunning: the MiniGrid action to take
  std::string why;  // with kFailed: the reason, in words
};

// True when `s`'s effect holds now in `env`: facing the object (go to), carrying it (pick up),
// carrying nothing (drop), a matching door open (open), standing on the goal (go to the goal).
// Explore has no such state (false).
bool SkillDone(const Skill& s, const env::MiniGridEnv& env);

// One skill being executed in one env.
class SkillRunner {
 public:
  // Starts `skill` with at most `max_steps` actions.
  void Start(const Skill& skill, const WorldModel& world, int max_steps);
  // The next action for the agent of `env`, whose current state `world` has observed; or done or
  // failed. Counts the actions it hands out.
  SkillStep Step(const env::MiniGridEnv& env, const WorldModel& world);
  const Skill& Current() const { return skill_; }
  int Steps() const { return steps_; }
  int MaxSteps() const { return max_steps_; }
  int ObjectsAtStart() const { return objects_at_start_; }
  // Puts a runner back where Current/Steps/MaxSteps/ObjectsAtStart say (checkpoints).
  void Restore(const Skill& skill, int max_steps, int steps, int objects_at_start) {
    skill_ = skill, max_steps_ = max_steps, steps_ = steps, objects_at_start_ = objects_at_start;
  }

 private:
  Skill skill_;
  int max_steps_ = 0;
  int steps_ = 0;
  int objects_at_start_ = 0;
};

// The action `s` takes now, ignoring step caps and explore's "something new" termination (what
// a teacher built from skills suggests in this state).
SkillStep SkillAction(const Skill& s, const env::MiniGridEnv& env, const WorldModel& world);

}  // namespace mira::skills
