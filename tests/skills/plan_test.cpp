#include "mira/skills/plan.h"

#include <catch2/catch.hpp>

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
