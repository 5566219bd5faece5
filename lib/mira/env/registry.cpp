// The env registry: names, parameter validation with defaults, and construction.
#include <algorithm>
#include <string>

#include "mira/env/env.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"

namespace mira::env {
namespace {

constexpr const char* kKnownEnvs =
    "doorkey, lavacrossing, redbluedoors, redball, distracted_doorkey, frozenlake";

// The largest distractor count of Distracted DoorKey: a quarter of the interior cells, so a
// valid placement is always found quickly.
int MaxDistractors(int size) { return (size - 2) * (size - 2) / 4; }

// Lava river candidates of a LavaCrossing grid (vertical plus horizontal).
int MaxRivers(int size) { return 2 * ((size - 3) / 2); }

std::vector<EnvDescription> MakeDescriptions() {
  const std::vector<ObsMode> grid_modes = {ObsMode::kSymbolic, ObsMode::kRgb};
  std::vector<EnvDescription> list;
  list.push_back({"doorkey",
                  "MiniGrid-DoorKey-{5x5,6x6,8x8,16x16}-v0",
                  "pick up the key, unlock the door, reach the goal",
                  kNumMiniGridActions,
                  grid_modes,
                  {{"size", "8", "5, 6, 8 or 16", "grid side N"},
                   {"max_steps", "0", ">= 0",
                    "step limit, also the reward scale; 0 = 10 * size^2 (8x8: 640)"}}});
  list.push_back({"lavacrossing",
                  "MiniGrid-LavaCrossingS{9N1,9N2,9N3,11N5}-v0",
                  "cross lava rivers through their single gaps to the goal",
                  kNumMiniGridActions,
                  grid_modes,
                  {{"size", "9", "9 or 11", "grid side S"},
                   {"rivers", "1 (size 9), 5 (size 11)", "1..6 for size 9, 1..8 for size 11",
                    "number of lava rivers N"},
                   {"max_steps", "0", ">= 0",
                    "step limit, also the reward scale; 0 = 4 * size^2 (S9: 324)"}}});
  list.push_back({"redbluedoors",
                  "MiniGrid-RedBlueDoors-{6x6,8x8}-v0",
                  "open the red door, then the blue door",
                  kNumMiniGridActions,
                  grid_modes,
                  {{"size", "6", "6 or 8", "inner room side (grid is 2*size x size)"},
                   {"max_steps", "0", ">= 0",
                    "step limit, also the reward scale; 0 = 20 * size^2 (6x6: 720)"}}});
  list.push_back(
      {"redball",
       "BabyAI-GoToRedBall{,Grey,NoDists}-v0",
       "go to the red ball in one 8x8 room",
       kNumMiniGridActions,
       grid_modes,
       {{"size", "8", "8", "BabyAI room size (fixed)"},
        {"num_distractors", "7", "0..10", "distractor objects (0 = NoDists)"},
        {"grey", "false", "true or false", "grey distractors (GoToRedBallGrey)"},
        {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 64 (room_size^2)"}}});
  list.push_back(
      {"distracted_doorkey",
       "mira",
       "DoorKey with ball and box distractors (definition in distracted_doorkey.cpp)",
       kNumMiniGridActions,
       grid_modes,
       {{"size", "8", "6, 8 or 16", "grid side N"},
        {"num_distractors", "4", "0..(size-2)^2/4 (size 8: 0..9)", "balls and boxes added"},
        {"max_steps", "0", ">= 0",
         "step limit, also the reward scale; 0 = 10 * size^2 (8: 640)"}}});
  list.push_back({"frozenlake",
                  "FrozenLake-v1 (map_name 4x4 / 8x8)",
                  "cross the frozen lake to the goal without falling into a hole",
                  kNumFrozenLakeActions,
                  {ObsMode::kIndex},
                  {{"size", "8", "4 or 8", "map side (the standard Gymnasium maps)"},
                   {"slippery", "true", "true or false", "1/3 intended, 1/3 each perpendicular"},
                   {"max_steps", "0", ">= 0",
                    "0 = 100 for 4x4, 200 for 8x8 (FrozenLake8x8-v1's limit; Gymnasium's "
                    "FrozenLake-v1 would use 100 even for 8x8)"}}});
  return list;
}

[[noreturn]] void Fail(const std::string& param, const std::string& message) {
  throw ParamError(param, message);
}

// Rejects a parameter that `env` does not use.
void RequireUnset(const EnvParams& p, const std::string& env, bool uses_size, bool uses_rivers,
                  bool uses_distractors, bool uses_grey, bool uses_slippery) {
  const std::string tail = " does not apply to " + env;
  if (!uses_size && p.size != 0) Fail("size", "size" + tail);
  if (!uses_rivers && p.rivers != 0) Fail("rivers", "rivers" + tail + " (only lavacrossing)");
  if (!uses_distractors && p.num_distractors != -1) {
    Fail("num_distractors", "num_distractors" + tail + " (only redball and distracted_doorkey)");
  }
  if (!uses_grey && p.grey) Fail("grey", "grey" + tail + " (only redball)");
  if (!uses_slippery && !p.slippery) Fail("slippery", "slippery" + tail + " (only frozenlake)");
}

}  // namespace

const std::vector<EnvDescription>& ListEnvs() {
  static const std::vector<EnvDescription> kList = MakeDescriptions();
  return kList;
}

const EnvDescription* FindEnv(const std::string& name) {
  for (const EnvDescription& d : ListEnvs()) {
    if (d.name == name) return &d;
  }
  return nullptr;
}

EnvParams ResolveParams(const EnvParams& params) {
  EnvParams p = params;
  const std::string& n = p.name;
  if (FindEnv(n) == nullptr) Fail("name", "unknown env '" + n + "'; known envs: " + kKnownEnvs);
  if (p.max_steps < 0) {
    Fail("max_steps",
         "max_steps must be >= 0 (0 = the env's default), got " + std::to_string(p.max_steps));
  }
  auto size_error = [&](const char* allowed) {
    Fail("size", n + " size must be " + allowed + ", got " + std::to_string(p.size));
  };
  if (n == "doorkey") {
    RequireUnset(p, n, true, false, false, false, false);
    if (p.size == 0) p.size = 8;
    if (p.size != 5 && p.size != 6 && p.size != 8 && p.size != 16) size_error("5, 6, 8 or 16");
    if (p.max_steps == 0) p.max_steps = 10 * p.size * p.size;
  } else if (n == "lavacrossing") {
    RequireUnset(p, n, true, true, false, false, false);
    if (p.size == 0) p.size = 9;
    if (p.size != 9 && p.size != 11) size_error("9 or 11");
    if (p.rivers == 0) p.rivers = p.size == 9 ? 1 : 5;
    if (p.rivers < 1 || p.rivers > MaxRivers(p.size)) {
      Fail("rivers", "lavacrossing rivers must be between 1 and " +
                         std::to_string(MaxRivers(p.size)) + " for size " + std::to_string(p.size) +
                         ", got " + std::to_string(p.rivers));
    }
    if (p.max_steps == 0) p.max_steps = 4 * p.size * p.size;
  } else if (n == "redbluedoors") {
    RequireUnset(p, n, true, false, false, false, false);
    if (p.size == 0) p.size = 6;
    if (p.size != 6 && p.size != 8) size_error("6 or 8");
    if (p.max_steps == 0) p.max_steps = 20 * p.size * p.size;
  } else if (n == "redball") {
    RequireUnset(p, n, true, false, true, true, false);
    if (p.size == 0) p.size = 8;
    if (p.size != 8) size_error("8 (the BabyAI room size)");
    if (p.num_distractors == -1) p.num_distractors = 7;
    if (p.num_distractors < 0 || p.num_distractors > 10) {
      Fail("num_distractors", "redball num_distractors must be between 0 and 10, got " +
                                  std::to_string(p.num_distractors));
    }
    if (p.max_steps == 0) p.max_steps = 64;
  } else if (n == "distracted_doorkey") {
    RequireUnset(p, n, true, false, true, false, false);
    if (p.size == 0) p.size = 8;
    if (p.size != 6 && p.size != 8 && p.size != 16) size_error("6, 8 or 16");
    if (p.num_distractors == -1) p.num_distractors = 4;
    if (p.num_distractors < 0 || p.num_distractors > MaxDistractors(p.size)) {
      Fail("num_distractors", "distracted_doorkey num_distractors must be between 0 and " +
                                  std::to_string(MaxDistractors(p.size)) + " for size " +
                                  std::to_string(p.size) + ", got " +
                                  std::to_string(p.num_distractors));
    }
    if (p.max_steps == 0) p.max_steps = 10 * p.size * p.size;
  } else {  // frozenlake
    RequireUnset(p, n, true, false, false, false, true);
    if (p.size == 0) p.size = 8;
    if (p.size != 4 && p.size != 8) size_error("4 or 8");
    if (p.max_steps == 0) p.max_steps = p.size == 4 ? 100 : 200;
  }
  return p;
}

std::unique_ptr<Env> MakeEnv(const EnvParams& params) {
  const EnvParams p = ResolveParams(params);
  if (p.name == "frozenlake") return std::make_unique<FrozenLakeEnv>(p);
  return std::make_unique<MiniGridEnv>(p);
}

const std::vector<std::string>& ActionNames(const std::string& env_name) {
  static const std::vector<std::string> kMiniGrid = {"left", "right",  "forward", "pickup",
                                                     "drop", "toggle", "done"};
  static const std::vector<std::string> kFrozenLake = {"left", "down", "right", "up"};
  return env_name == "frozenlake" ? kFrozenLake : kMiniGrid;
}

}  // namespace mira::env
