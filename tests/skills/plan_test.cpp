// Plans over skills: the shortest plan of a level, the verifier and its feedback, the executor
// and its checkpoints, and plan progress as a potential.
#include "mira/skills/plan.h"

#include <catch2/catch.hpp>
#include <set>
#include <string>
#include <vector>

#include "env/env_test_util.h"
#include "mira/core/blob.h"
#include "mira/core/error.h"
#include "mira/env/minigrid.h"

using mira::env::EnvParams;
using mira::env::MiniGridEnv;
using mira::skills::Plan;
using mira::skills::PlanText;
using mira::skills::ShortestPlan;
using mira::skills::VerifyPlan;

namespace {

MiniGridEnv Level(const std::string& name, uint64_t seed, int size = 0) {
  EnvParams p;
  p.name = name;
  p.size = size;
  MiniGridEnv e(p);
  e.Reset(seed);
  return e;
}

}  // namespace

TEST_CASE("the shortest plan of every MiniGrid task verifies", "[skills][plan]") {
  for (const std::string name :
       {"doorkey", "distracted_doorkey", "lavacrossing", "redbluedoors", "redball"}) {
    for (uint64_t seed = 0; seed < 20; ++seed) {
      const MiniGridEnv e = Level(name, seed);
      const Plan plan = ShortestPlan(e);
      INFO(name << " level " << seed << ": " << PlanText(plan));
      REQUIRE_FALSE(plan.empty());
      const auto v = VerifyPlan(e, plan, 200);
      INFO(v.why);
      CHECK(v.ok);
    }
  }
}

namespace mira::skills {
namespace {

using env::Cell;
using env::MiniGridState;
using env::Task;
using env::testing::Loaded;
using env::testing::Parse;

const Skill kPickupYellowKey{SkillKind::kPickup, env::kKey, env::kYellow};
const Skill kOpenYellowDoor{SkillKind::kOpen, env::kDoor, env::kYellow};
const Skill kGoal{SkillKind::kGoToGoal, env::kGoal, -1};
const Skill kExplore{SkillKind::kExplore, 0, -1};

// A DoorKey level small enough to solve by hand: the agent at (1, 4) facing east, the yellow key
// at (2, 2), the locked yellow door at (4, 3), the goal at (6, 4). Shortest solution: forward,
// left, forward, pick up (facing the key from (2, 3)); right, forward, toggle (facing the door
// from (3, 3)); forward, forward, forward, right, forward (through the door to (6, 3), then
// down): 4 + 3 + 5 = 12 actions.
MiniGridState HandLevel() {
  return Parse(Task::kDoorKey, {"WWWWWWWWWWWWWWWW",  //
                                "WW      WW    WW",  //
                                "WW  KY  WW    WW",  //
                                "WW      LY    WW",  //
                                "WW>>    WW  GGWW",  //
                                "WWWWWWWWWWWWWWWW"});
}

bool OnGoal(const MiniGridEnv& e) {
  return e.CellAt(e.AgentPos().x, e.AgentPos().y).type == env::kGoal;
}

// What executing a plan with a PlanExecutor did.
struct Played {
  bool success = false;
  std::vector<int> actions;
  SkillStep last;  // the step that ended it (done or failed)
};

// Runs `exec` in `e` until it finishes, fails or the episode ends; observes fully or not.
Played Play(MiniGridEnv& e, WorldModel& world, PlanExecutor& exec, bool full,
            PlanProgress* progress = nullptr, std::vector<double>* potentials = nullptr) {
  Played out;
  for (int guard = 0; guard < 5000; ++guard) {
    world.Observe(e, full);
    if (progress) {
      progress->Update(e);
      potentials->push_back(progress->Potential());
    }
    if (e.Done()) return out;
    const SkillStep step = exec.Step(e, world);
    if (step.status != SkillStatus::kRunning) {
      out.last = step;
      return out;
    }
    const env::StepResult r = e.Step(step.action);
    out.actions.push_back(step.action);
    out.success = out.success || (r.terminated && r.reward > 0.0);
  }
  FAIL("the executor did not stop");
  return out;
}

TEST_CASE("the shortest plan of a hand-made level is the three steps, in its colours",
          "[skills][plan]") {
  const MiniGridEnv e = Loaded(HandLevel());
  const Plan plan = ShortestPlan(e);
  CHECK(plan == Plan{kPickupYellowKey, kOpenYellowDoor, kGoal});
  CHECK(PlanText(plan) == "1. pick up the yellow key; 2. open the yellow door; 3. go to the goal");
  CHECK(PlanText({}).empty());
  const Verdict v = VerifyPlan(e, plan, 50);
  CHECK(v.ok);
  CHECK(v.failed_step == -1);
  CHECK(v.why.empty());
  CHECK(v.actions == 12);
  CHECK(env::testing::ShortestSolution(e) == 12);
  CHECK(Feedback(plan, v).empty());
  // The verifier works on a copy.
  CHECK(env::testing::StateKey(e) == env::testing::StateKey(Loaded(HandLevel())));
}

TEST_CASE("the shortest plan names each task's objects in their colours", "[skills][plan]") {
  for (uint64_t seed = 0; seed < 20; ++seed) {
    for (const std::string name : {"doorkey", "distracted_doorkey"}) {
      const MiniGridEnv e = Level(name, seed);
      int door_colour = -1;
      for (int y = 0; y < e.Height(); ++y) {
        for (int x = 0; x < e.Width(); ++x) {
          if (e.CellAt(x, y).type == env::kDoor) door_colour = e.CellAt(x, y).colour;
        }
      }
      REQUIRE(door_colour >= 0);
      CHECK(ShortestPlan(e) == Plan{{SkillKind::kPickup, env::kKey, door_colour},
                                    {SkillKind::kOpen, env::kDoor, door_colour},
                                    kGoal});
    }
    CHECK(ShortestPlan(Level("lavacrossing", seed)) == Plan{kGoal});
    CHECK(ShortestPlan(Level("redbluedoors", seed)) ==
          Plan{{SkillKind::kOpen, env::kDoor, env::kRed},
               {SkillKind::kOpen, env::kDoor, env::kBlue}});
    CHECK(ShortestPlan(Level("redball", seed)) == Plan{{SkillKind::kGoTo, env::kBall, env::kRed}});
  }
}

TEST_CASE("a level that cannot be solved has no shortest plan", "[skills][plan]") {
  // The key is locked in with the goal.
  MiniGridState s = HandLevel();
  s.At(2, 2) = env::kEmptyCell;
  s.At(5, 1) = Cell{env::kKey, env::kYellow, 0, 0};
  CHECK(ShortestPlan(Loaded(s)).empty());
  // The key and door are fine but the goal is walled in.
  MiniGridState walled = HandLevel();
  walled.At(5, 4) = env::kGreyWall;
  walled.At(6, 3) = env::kGreyWall;
  CHECK(ShortestPlan(Loaded(walled)).empty());
}

TEST_CASE("the verifier rejects wrong plans at the step that fails, saying why", "[skills][plan]") {
  const MiniGridEnv e = Loaded(HandLevel());
  const Skill red_key{SkillKind::kPickup, env::kKey, env::kRed};
  const Skill blue_door{SkillKind::kOpen, env::kDoor, env::kBlue};
  struct Case {
    const char* what;
    Plan plan;
    int failed_step;
    std::vector<std::string> words;  // the reason names the problem
  };
  const std::vector<Case> cases = {
      {"door before key",
       {kOpenYellowDoor, kPickupYellowKey, kGoal},
       0,
       {"yellow door", "locked", "key"}},
      {"wrong key colour", {red_key, kOpenYellowDoor, kGoal}, 0, {"no red key"}},
      {"wrong door colour", {kPickupYellowKey, blue_door, kGoal}, 1, {"no blue door"}},
      {"missing the door", {kPickupYellowKey, kGoal}, 1, {"no known path", "goal"}},
      {"key dropped before the door",
       {kPickupYellowKey, {SkillKind::kDrop, 0, -1}, kOpenYellowDoor, kGoal},
       2,
       {"locked", "key"}},
      {"drop with empty hands",
       {{SkillKind::kDrop, 0, -1}, kPickupYellowKey},
       0,
       {"nothing to drop"}},
      {"ends before the goal",
       {kPickupYellowKey, kOpenYellowDoor},
       2,
       {"not done", "goal", "remains"}},
      {"empty plan", {}, 0, {"not done", "key"}},
      {"go to a ball there is none of",
       {{SkillKind::kGoTo, env::kBall, -1}, kGoal},
       0,
       {"no ball"}},
  };
  for (const Case& c : cases) {
    INFO(c.what << ": " << PlanText(c.plan));
    const Verdict v = VerifyPlan(e, c.plan, 50);
    INFO(v.why);
    CHECK_FALSE(v.ok);
    CHECK(v.failed_step == c.failed_step);
    for (const std::string& w : c.words) CHECK(v.why.find(w) != std::string::npos);
    const std::string feedback = Feedback(c.plan, v);
    INFO(feedback);
    if (c.failed_step < static_cast<int>(c.plan.size())) {
      std::string expected = "Step ";
      expected += std::to_string(c.failed_step + 1);
      expected += " ('";
      expected += SkillText(c.plan[c.failed_step]);
      expected += "') fails: ";
      expected += v.why;
      expected += ".";
      CHECK(feedback == expected);
    } else {
      std::string expected = "The plan does not finish the task: ";
      expected += v.why;
      expected += ".";
      CHECK(feedback == expected);
    }
  }
  // Too tight a step cap fails the step that needs more.
  const Verdict tight = VerifyPlan(e, {kPickupYellowKey, kOpenYellowDoor, kGoal}, 3);
  CHECK_FALSE(tight.ok);
  CHECK(tight.failed_step == 0);
  CHECK(tight.why.find("took 3 steps") != std::string::npos);
  CHECK(VerifyPlan(e, {kPickupYellowKey, kOpenYellowDoor, kGoal}, 5).ok);  // 4, 3, 5 needed
  const Verdict short_goal = VerifyPlan(e, {kPickupYellowKey, kOpenYellowDoor, kGoal}, 4);
  CHECK(short_goal.failed_step == 2);
  CHECK(short_goal.actions == 4 + 3 + 4);
}

TEST_CASE("a plan executor runs the shortest plan to success under full observability",
          "[skills][plan]") {
  int runs = 0;
  for (const std::string name :
       {"doorkey", "distracted_doorkey", "lavacrossing", "redbluedoors", "redball"}) {
    for (uint64_t seed = 0; seed < 20; ++seed) {
      MiniGridEnv e = Level(name, seed);
      const Plan plan = ShortestPlan(e);
      const Verdict v = VerifyPlan(e, plan, 300);
      WorldModel world;
      world.Observe(e, true);
      PlanExecutor exec;
      exec.Start(plan, world, 300);
      CHECK(exec.Active());
      CHECK(exec.CurrentStep() == 0);
      CHECK(exec.GetPlan() == plan);
      const Played p = Play(e, world, exec, true);
      INFO(name << " level " << seed << ": " << PlanText(plan) << " " << p.last.why);
      CHECK(p.success);
      // The verifier executes the same skills on the same knowledge: the same actions.
      CHECK(static_cast<int>(p.actions.size()) == v.actions);
      ++runs;
    }
  }
  CHECK(runs == 100);
}

TEST_CASE("a plan executor reports the failing step and then stays put", "[skills][plan]") {
  MiniGridEnv e = Loaded(HandLevel());
  WorldModel world;
  world.Observe(e, true);
  PlanExecutor exec;
  exec.Start({kPickupYellowKey, {SkillKind::kOpen, env::kDoor, env::kBlue}, kGoal}, world, 50);
  const Played p = Play(e, world, exec, true);
  CHECK_FALSE(p.success);
  CHECK(p.last.status == SkillStatus::kFailed);
  CHECK(p.last.why.find("blue door") != std::string::npos);
  CHECK(exec.Active());
  CHECK(exec.CurrentStep() == 1);
  CHECK(p.actions.size() == 4);  // the pickup only
  CHECK(e.Carrying().type == env::kKey);
  // An empty plan is finished at once.
  PlanExecutor none;
  none.Start({}, world, 50);
  CHECK_FALSE(none.Active());
  CHECK(none.Step(e, world).status == SkillStatus::kDone);
}

TEST_CASE("a plan executor saved mid-plan continues exactly as the original", "[skills][plan]") {
  const std::string magic = "MIRATEST";
  for (const std::string name : {"doorkey", "redbluedoors", "distracted_doorkey"}) {
    for (uint64_t seed = 0; seed < 5; ++seed) {
      for (const int cut : {0, 1, 4, 9, 15}) {
        MiniGridEnv e = Level(name, seed);
        // Partial observability with explore steps, so what each runner saw at its start counts.
        Plan plan;
        for (const Skill& s : ShortestPlan(e)) {
          plan.push_back(kExplore);
          plan.push_back(s);
        }
        WorldModel world;
        world.Observe(e, false);
        PlanExecutor a;
        a.Start(plan, world, 200);
        int done = 0;
        SkillStep step;
        for (; done < cut; ++done) {
          step = a.Step(e, world);
          if (step.status != SkillStatus::kRunning) break;
          e.Step(step.action);
          world.Observe(e, false);
        }
        core::BlobWriter w(magic, 1);
        a.Save(w);
        const std::string blob = w.Finish();
        core::BlobReader in(blob, magic, 1, "plan executor");
        PlanExecutor b;
        b.Load(in);
        in.ExpectEnd();
        CHECK(b.GetPlan() == a.GetPlan());
        CHECK(b.CurrentStep() == a.CurrentStep());
        CHECK(b.Active() == a.Active());
        core::BlobWriter again(magic, 1);
        b.Save(again);
        CHECK(again.Finish() == blob);
        MiniGridEnv e2 = e;
        WorldModel world2;
        world2.Load(world.Save());
        INFO(name << " level " << seed << " cut after " << done);
        for (int t = 0; t < 2000; ++t) {
          const SkillStep sa = a.Step(e, world), sb = b.Step(e2, world2);
          REQUIRE(sa.status == sb.status);
          REQUIRE(sa.action == sb.action);
          REQUIRE(sa.why == sb.why);
          REQUIRE(a.CurrentStep() == b.CurrentStep());
          if (sa.status != SkillStatus::kRunning || e.Done()) break;
          e.Step(sa.action);
          e2.Step(sb.action);
          world.Observe(e, false);
          world2.Observe(e2, false);
        }
        CHECK(env::testing::StateKey(e) == env::testing::StateKey(e2));
      }
    }
  }
}

TEST_CASE("a plan executor restored mid-step keeps the step's used-up budget", "[skills][plan]") {
  // Picking up the key needs 4 actions. Cut after 2: with a cap of 3 the original has 1 left, a
  // copy that forgot the 2 taken would have 3.
  for (const int cap : {3, 4}) {
    MiniGridEnv e = Loaded(HandLevel());
    WorldModel world;
    world.Observe(e, true);
    PlanExecutor a;
    a.Start({kPickupYellowKey, kOpenYellowDoor, kGoal}, world, cap);
    for (int i = 0; i < 2; ++i) {
      const SkillStep s = a.Step(e, world);
      REQUIRE(s.status == SkillStatus::kRunning);
      e.Step(s.action);
      world.Observe(e, true);
    }
    core::BlobWriter w("MIRATEST", 1);
    a.Save(w);
    const std::string blob = w.Finish();
    core::BlobReader in(blob, "MIRATEST", 1, "plan executor");
    PlanExecutor b;
    b.Load(in);
    MiniGridEnv e2 = e;
    WorldModel world2 = world;
    const Played pa = Play(e, world, a, true), pb = Play(e2, world2, b, true);
    INFO("cap " << cap << ": " << pa.last.why);
    CHECK(pa.actions == pb.actions);
    CHECK(pa.last.status == pb.last.status);
    CHECK(pa.last.why == pb.last.why);
    // Cap 3: one more action, then the pickup is out of steps. Cap 4: the pickup's last 2, the
    // door's 3, then 4 of the 5 the goal needs.
    CHECK_FALSE(pa.success);
    CHECK(pa.last.status == SkillStatus::kFailed);
    CHECK(static_cast<int>(pa.actions.size()) == (cap == 3 ? 1 : 9));
    CHECK(pa.last.why.find(cap == 3 ? "'pick up the yellow key' took 3 steps"
                                    : "'go to the goal' took 4 steps") == 0);
  }
}

TEST_CASE("a plan executor refuses an inconsistent saved state", "[skills][plan]") {
  const auto blob = [](uint32_t plan_size, int next, uint32_t current_size) {
    core::BlobWriter w("MIRATEST", 1);
    w.U32(plan_size);
    for (uint32_t i = 0; i < plan_size; ++i) {
      w.U8(static_cast<uint8_t>(SkillKind::kGoToGoal));
      w.U8(env::kGoal);
      w.I32(-1);
    }
    w.I32(next);
    w.I32(50);
    w.U32(current_size);
    for (uint32_t i = 0; i < current_size; ++i) {
      w.U8(static_cast<uint8_t>(SkillKind::kGoToGoal));
      w.U8(env::kGoal);
      w.I32(-1);
    }
    w.I32(0);
    w.I32(50);
    w.I32(0);
    return w.Finish();
  };
  const auto load = [](const std::string& b) {
    core::BlobReader in(b, "MIRATEST", 1, "plan executor");
    PlanExecutor exec;
    exec.Load(in);
  };
  CHECK_NOTHROW(load(blob(2, 1, 1)));
  CHECK_NOTHROW(load(blob(2, 2, 1)));
  CHECK_THROWS_AS(load(blob(2, 3, 1)), core::RuntimeError);
  CHECK_THROWS_AS(load(blob(2, -1, 1)), core::RuntimeError);
  CHECK_THROWS_AS(load(blob(2, 0, 0)), core::RuntimeError);
  CHECK_THROWS_AS(load(blob(2, 0, 2)), core::RuntimeError);
  CHECK_THROWS_AS(load(blob(kMaxPlanSteps + 1, 0, 1)), core::RuntimeError);
}

TEST_CASE("plans save and load, and bad plans are refused", "[skills][plan]") {
  const Plan plan = {kExplore,
                     kPickupYellowKey,
                     {SkillKind::kDrop, 0, -1},
                     {SkillKind::kGoTo, env::kBall, env::kGrey},
                     kOpenYellowDoor,
                     kGoal};
  core::BlobWriter w("MIRATEST", 1);
  SavePlan(plan, w);
  SavePlan({}, w);
  const std::string blob = w.Finish();
  core::BlobReader in(blob, "MIRATEST", 1, "plan");
  CHECK(LoadPlan(in) == plan);
  CHECK(LoadPlan(in).empty());
  in.ExpectEnd();
  const auto bad = [](uint8_t kind, int colour) {
    core::BlobWriter bw("MIRATEST", 1);
    bw.U32(1);
    bw.U8(kind);
    bw.U8(env::kKey);
    bw.I32(colour);
    const std::string b = bw.Finish();
    core::BlobReader br(b, "MIRATEST", 1, "plan");
    return LoadPlan(br);
  };
  CHECK(bad(static_cast<uint8_t>(SkillKind::kPickup), env::kGrey).size() == 1);
  CHECK_THROWS_AS(bad(6, -1), core::RuntimeError);
  CHECK_THROWS_AS(bad(static_cast<uint8_t>(SkillKind::kPickup), 6), core::RuntimeError);
  CHECK_THROWS_AS(bad(static_cast<uint8_t>(SkillKind::kPickup), -2), core::RuntimeError);
}

TEST_CASE("plan progress rises with each step's effect, in order, to the plan's end",
          "[skills][plan]") {
  MiniGridEnv e = Loaded(HandLevel());
  const Plan plan = ShortestPlan(e);
  REQUIRE(plan.size() == 3);
  WorldModel world;
  world.Observe(e, true);
  PlanExecutor exec;
  exec.Start(plan, world, 50);
  PlanProgress progress;
  progress.Start(&plan);
  std::vector<double> potentials;
  MiniGridEnv shadow = e;
  const Played p = Play(e, world, exec, true, &progress, &potentials);
  REQUIRE(p.success);
  // Replay the actions and work out by hand how many steps' effects have held, in order.
  REQUIRE(potentials.size() == p.actions.size() + 1);
  int expected = 0;
  for (size_t t = 0; t < potentials.size(); ++t) {
    if (t > 0) shadow.Step(p.actions[t - 1]);
    if (expected == 0 && shadow.Carrying().type == env::kKey) expected = 1;
    if (expected == 1 && shadow.CellAt(4, 3).state == env::kOpen) expected = 2;
    if (expected == 2 && OnGoal(shadow)) expected = 3;
    INFO("after " << t << " actions");
    CHECK(potentials[t] == Approx(expected / 3.0));
  }
  CHECK(potentials.front() == 0.0);
  CHECK(potentials.back() == 1.0);
  CHECK(progress.Done() == 3);
  // The pickup is the 4th action, the toggle the 7th.
  CHECK(potentials[3] == 0.0);
  CHECK(potentials[4] == Approx(1.0 / 3));
  CHECK(potentials[6] == Approx(1.0 / 3));
  CHECK(potentials[7] == Approx(2.0 / 3));
}

TEST_CASE("plan progress passes over explore steps and keeps the plan's order", "[skills][plan]") {
  MiniGridEnv e = Loaded(HandLevel());
  const Plan plan = {kExplore, kPickupYellowKey, kExplore, kOpenYellowDoor, kExplore, kGoal};
  PlanProgress progress;
  CHECK(progress.Potential() == 0.0);  // no plan yet
  progress.Update(e);
  CHECK(progress.Done() == 0);
  progress.Start(&plan);
  CHECK(progress.Done() == 0);
  progress.Update(e);
  CHECK(progress.Done() == 1);
  for (int a : {env::kForward, env::kLeft, env::kForward, env::kPickup}) e.Step(a);
  progress.Update(e);
  CHECK(progress.Done() == 3);
  CHECK(progress.Potential() == Approx(0.5));
  for (int a : {env::kRight, env::kForward, env::kToggle}) e.Step(a);
  progress.Update(e);
  CHECK(progress.Done() == 5);
  for (int a : {env::kForward, env::kForward, env::kRight, env::kForward, env::kLeft}) e.Step(a);
  progress.Update(e);
  CHECK(progress.Done() == 5);
  e.Step(env::kForward);
  CHECK(e.Done());
  progress.Update(e);
  CHECK(progress.Done() == 6);
  CHECK(progress.Potential() == 1.0);

  // A later step's effect does not count before the earlier step's.
  MiniGridState held = HandLevel();
  held.carrying = Cell{env::kKey, env::kYellow, 0, 0};
  held.At(2, 2) = env::kEmptyCell;
  const MiniGridEnv h = Loaded(held);
  const Plan backwards = {kOpenYellowDoor, kPickupYellowKey, kGoal};
  PlanProgress order;
  order.Start(&backwards);
  order.Update(h);
  CHECK(order.Done() == 0);
  // Starting with steps already done.
  order.Start(&backwards, 1);
  order.Update(h);
  CHECK(order.Done() == 2);
  CHECK(order.Potential() == Approx(2.0 / 3));
  const Plan empty;
  order.Start(&empty);
  order.Update(h);
  CHECK(order.Potential() == 0.0);
}

TEST_CASE("plan progress along each task's shortest plan is monotone and ends at the top",
          "[skills][plan]") {
  for (const std::string name :
       {"doorkey", "distracted_doorkey", "lavacrossing", "redbluedoors", "redball"}) {
    for (uint64_t seed = 0; seed < 20; ++seed) {
      MiniGridEnv e = Level(name, seed);
      const Plan plan = ShortestPlan(e);
      WorldModel world;
      world.Observe(e, true);
      PlanExecutor exec;
      exec.Start(plan, world, 300);
      PlanProgress progress;
      progress.Start(&plan);
      std::vector<double> potentials;
      const Played p = Play(e, world, exec, true, &progress, &potentials);
      INFO(name << " level " << seed << ": " << PlanText(plan));
      REQUIRE(p.success);
      CHECK(potentials.front() == 0.0);
      for (size_t t = 1; t < potentials.size(); ++t) CHECK(potentials[t] >= potentials[t - 1]);
      const double n = static_cast<double>(plan.size());
      CHECK(potentials.back() >= (n - 1) / n - 1e-12);
      CHECK(potentials.back() <= 1.0);
      // Every step's effect showed at some point: each level 0, 1/n, ..., was passed through.
      std::set<double> levels(potentials.begin(), potentials.end());
      CHECK(levels.size() >= plan.size());
    }
  }
}

TEST_CASE("explore steps in a plan are no-ops for the verifier, which sees everything",
          "[skills][plan]") {
  for (uint64_t seed = 0; seed < 10; ++seed) {
    env::EnvParams p;
    p.name = "doorkey";
    p.size = 8;
    MiniGridEnv e(p);
    e.Reset(seed);
    Plan plan;
    for (const auto& s : ShortestPlan(e)) {
      plan.push_back(kExplore);
      plan.push_back(s);
    }
    const auto v = VerifyPlan(e, plan, 200);
    INFO(v.why);
    CHECK(v.ok);
    CHECK(v.actions == VerifyPlan(e, ShortestPlan(e), 200).actions);
  }
}

}  // namespace
}  // namespace mira::skills
