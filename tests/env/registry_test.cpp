// The registry: names, defaults filled by ResolveParams, and its errors.
#include <algorithm>
#include <catch2/catch.hpp>
#include <set>
#include <string>

#include "mira/env/env.h"

namespace mira::env {
namespace {

EnvParams Named(const std::string& name) {
  EnvParams p;
  p.name = name;
  return p;
}

TEST_CASE("the registry lists every env in a stable order", "[env][registry]") {
  std::vector<std::string> names;
  for (const EnvDescription& d : ListEnvs()) names.push_back(d.name);
  CHECK(names == std::vector<std::string>{"doorkey", "lavacrossing", "redbluedoors", "redball",
                                          "distracted_doorkey", "frozenlake"});
  REQUIRE(FindEnv("doorkey") != nullptr);
  CHECK(FindEnv("doorkey")->num_actions == 7);
  CHECK(FindEnv("frozenlake")->num_actions == 4);
  CHECK(FindEnv("frozenlake")->obs_modes == std::vector<ObsMode>{ObsMode::kIndex});
  CHECK(FindEnv("redball")->obs_modes.front() == ObsMode::kSymbolic);
  CHECK(FindEnv("nope") == nullptr);
}

TEST_CASE("ResolveParams fills MiniGrid's defaults", "[env][registry]") {
  const EnvParams dk = ResolveParams(Named("doorkey"));
  CHECK(dk.size == 8);
  CHECK(dk.max_steps == 640);
  EnvParams dk5 = Named("doorkey");
  dk5.size = 5;
  CHECK(ResolveParams(dk5).max_steps == 250);
  const EnvParams lava = ResolveParams(Named("lavacrossing"));
  CHECK(lava.size == 9);
  CHECK(lava.rivers == 1);
  CHECK(lava.max_steps == 324);
  EnvParams lava11 = Named("lavacrossing");
  lava11.size = 11;
  CHECK(ResolveParams(lava11).rivers == 5);
  CHECK(ResolveParams(lava11).max_steps == 484);
  const EnvParams rbd = ResolveParams(Named("redbluedoors"));
  CHECK(rbd.size == 6);
  CHECK(rbd.max_steps == 720);
  const EnvParams ball = ResolveParams(Named("redball"));
  CHECK(ball.num_distractors == 7);
  CHECK(ball.max_steps == 64);
  const EnvParams ddk = ResolveParams(Named("distracted_doorkey"));
  CHECK(ddk.size == 8);
  CHECK(ddk.num_distractors == 4);
  CHECK(ddk.max_steps == 640);
  const EnvParams lake = ResolveParams(Named("frozenlake"));
  CHECK(lake.size == 8);
  CHECK(lake.slippery);
  CHECK(lake.max_steps == 200);
  EnvParams lake4 = Named("frozenlake");
  lake4.size = 4;
  CHECK(ResolveParams(lake4).max_steps == 100);
}

TEST_CASE("ResolveParams keeps an explicit max_steps and is idempotent", "[env][registry]") {
  EnvParams p = Named("redball");
  p.max_steps = 300;
  const EnvParams r = ResolveParams(p);
  CHECK(r.max_steps == 300);
  CHECK(ResolveParams(r) == r);
  for (const EnvDescription& d : ListEnvs()) {
    const EnvParams once = ResolveParams(Named(d.name));
    CHECK(ResolveParams(once) == once);
    CHECK(MakeEnv(once)->MaxSteps() == once.max_steps);
  }
}

// Runs ResolveParams and returns the ParamError's field and message.
std::pair<std::string, std::string> ErrorOf(const EnvParams& p) {
  try {
    ResolveParams(p);
  } catch (const ParamError& e) {
    return {e.param(), e.what()};
  }
  return {"", "no error"};
}

TEST_CASE("ResolveParams rejects invalid values and says what is allowed", "[env][registry]") {
  EnvParams p = Named("doorkey");
  p.size = 7;
  CHECK(ErrorOf(p) ==
        std::pair<std::string, std::string>{"size", "doorkey size must be 5, 6, 8 or 16, got 7"});
  p = Named("lavacrossing");
  p.rivers = 7;
  CHECK(ErrorOf(p) ==
        std::pair<std::string, std::string>{
            "rivers", "lavacrossing rivers must be between 1 and 6 for size 9, got 7"});
  p = Named("lavacrossing");
  p.size = 10;
  CHECK(ErrorOf(p).second == "lavacrossing size must be 9 or 11, got 10");
  p = Named("redbluedoors");
  p.size = 5;
  CHECK(ErrorOf(p).second == "redbluedoors size must be 6 or 8, got 5");
  p = Named("redball");
  p.num_distractors = 11;
  CHECK(ErrorOf(p) ==
        std::pair<std::string, std::string>{
            "num_distractors", "redball num_distractors must be between 0 and 10, got 11"});
  p = Named("distracted_doorkey");
  p.num_distractors = 10;
  CHECK(ErrorOf(p).second ==
        "distracted_doorkey num_distractors must be between 0 and 9 for size 8, got 10");
  p = Named("frozenlake");
  p.size = 6;
  CHECK(ErrorOf(p).second == "frozenlake size must be 4 or 8, got 6");
  p = Named("doorkey");
  p.max_steps = -1;
  CHECK(ErrorOf(p) == std::pair<std::string, std::string>{
                          "max_steps", "max_steps must be >= 0 (0 = the env's default), got -1"});
  p = Named("gridworld");
  CHECK(ErrorOf(p).first == "name");
  CHECK_THAT(ErrorOf(p).second, Catch::StartsWith("unknown env 'gridworld'; known envs: doorkey"));
}

TEST_CASE("ResolveParams rejects parameters that do not apply to the env", "[env][registry]") {
  EnvParams p = Named("doorkey");
  p.rivers = 2;
  CHECK(ErrorOf(p) == std::pair<std::string, std::string>{
                          "rivers", "rivers does not apply to doorkey (only lavacrossing)"});
  p = Named("doorkey");
  p.slippery = false;
  CHECK(ErrorOf(p) == std::pair<std::string, std::string>{
                          "slippery", "slippery does not apply to doorkey (only frozenlake)"});
  p = Named("frozenlake");
  p.num_distractors = 3;
  CHECK(ErrorOf(p).second ==
        "num_distractors does not apply to frozenlake (only redball and distracted_doorkey)");
  p = Named("lavacrossing");
  p.grey = true;
  CHECK(ErrorOf(p).second == "grey does not apply to lavacrossing (only redball)");
  p = Named("redball");
  p.size = 6;
  CHECK(ErrorOf(p).second == "redball size must be 8 (the BabyAI room size), got 6");
}

TEST_CASE("MakeEnv applies ResolveParams to raw params", "[env][registry]") {
  auto env = MakeEnv(Named("lavacrossing"));
  CHECK(env->Params() == ResolveParams(Named("lavacrossing")));
  CHECK(env->NumActions() == 7);
  EnvParams bad = Named("doorkey");
  bad.size = 3;
  CHECK_THROWS_AS(MakeEnv(bad), ParamError);
}

TEST_CASE("every env describes itself completely", "[env][registry]") {
  std::set<std::string> fields;
  for (const ParamField& f : ParamFields()) {
    CHECK(fields.insert(f.name).second);
    CHECK((f.int_member != nullptr) != (f.bool_member != nullptr));
  }
  for (const EnvDescription& d : ListEnvs()) {
    INFO(d.name);
    CHECK(d.resolve != nullptr);
    CHECK(d.make != nullptr);
    CHECK_FALSE(d.legend.empty());
    CHECK(static_cast<int>(d.action_names.size()) == d.num_actions);
    REQUIRE(static_cast<int>(d.action_words.size()) == d.num_actions);
    // No word names two actions.
    std::set<std::string> words(d.action_names.begin(), d.action_names.end());
    size_t count = d.action_names.size();
    for (const auto& w : d.action_words) {
      words.insert(w.begin(), w.end());
      count += w.size();
    }
    CHECK(words.size() == count);
    // Every parameter it declares is a field a config can set.
    for (const ParamDoc& p : d.params) CHECK(fields.count(p.name) == 1);
    // What it makes is what it describes.
    const auto e = MakeEnv(Named(d.name));
    CHECK(e->NumActions() == d.num_actions);
    CHECK(e->Params().name == d.name);
    CHECK(ActionNames(d.name) == d.action_names);
  }
  CHECK_FALSE(FindEnv("frozenlake")->has_direction);
  CHECK_FALSE(FindEnv("frozenlake")->grid_world);
  CHECK(FindEnv("doorkey")->has_direction);
  CHECK(FindEnv("doorkey")->grid_world);
}

TEST_CASE("DeterministicParams turns FrozenLake's slips off and leaves the rest alone",
          "[env][registry]") {
  EnvParams lake = Named("frozenlake");
  CHECK(lake.slippery);
  CHECK_FALSE(DeterministicParams(lake).slippery);
  EnvParams dk = Named("doorkey");
  dk.size = 5;
  CHECK(DeterministicParams(dk) == dk);
}

}  // namespace
}  // namespace mira::env
