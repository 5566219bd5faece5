// BabyAI-GoToRedBall{,Grey,NoDists}: its declaration and its level generator (the GoTo
// verifier is in the engine's step, minigrid.cpp).
#include <string>

#include "mira/core/check.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"

namespace mira::env {
namespace {
constexpr const char* kGoToTheMission = "go to the red ball";
constexpr const char* kGoToAMission = "go to a red ball";
}  // namespace

EnvDescription RedBallDescription() {
  EnvDescription d = MiniGridDescription();
  d.name = "redball";
  d.reference = "BabyAI-GoToRedBall{,Grey,NoDists}-v0";
  d.summary = "go to the red ball in one 8x8 room";
  // num_distractors was num_dists until it took distracted_doorkey's name.
  d.params = {
      {"size", "8", "8", "BabyAI room size (fixed)"},
      {"num_distractors", "7", "0..10", "distractor objects (0 = NoDists)", "num_dists"},
      {"grey", "false", "true or false", "grey distractors (GoToRedBallGrey)"},
      {"max_steps", "0", ">= 0", "step limit, also the reward scale; 0 = 64 (room_size^2)"}};
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 8;
    if (p.size != 8) SizeError(p, "8 (the BabyAI room size)");
    if (p.num_distractors == -1) p.num_distractors = 7;
    if (p.num_distractors < 0 || p.num_distractors > 10) {
      ParamFail("num_distractors", "redball num_distractors must be between 0 and 10, got " +
                                       std::to_string(p.num_distractors));
    }
    if (p.max_steps == 0) p.max_steps = 64;
  };
  return d;
}

const char* GenerateGoToRedBall(GridCore& g, core::Rng& rng, int num_dists, bool grey) {
  constexpr int kRoom = 8;
  static constexpr uint8_t kDistractorTypes[3] = {kKey, kBall, kBox};
  while (true) {
    g.Clear(kRoom, kRoom);
    g.WallRect(0, 0, kRoom, kRoom);
    g.agent = FreeCells(g, 0, 0, kRoom, kRoom).Pick(rng);
    g.dir = static_cast<int>(rng.UniformInt(0, 4));
    // BabyAI's place_in_room: a free cell at Manhattan distance >= 2 from the agent.
    auto place = [&](Cell c) {
      CellList list;
      const CellList free = FreeCells(g, 0, 0, kRoom, kRoom);
      for (int i = 0; i < free.size; ++i) {
        if (Manhattan(free.cells[i], g.agent) >= 2) list.Add(free.cells[i]);
      }
      g.cells[list.Pick(rng)] = c;
    };
    place(MakeCell(kBall, kRed));
    for (int d = 0; d < num_dists; ++d) {
      const auto colour = static_cast<uint8_t>(rng.UniformInt(0, kNumColours));
      const uint8_t type = kDistractorTypes[rng.UniformInt(0, 3)];
      place(MakeCell(type, grey ? static_cast<uint8_t>(kGrey) : colour));
    }
    if (!AllObjectsReachable(g)) continue;  // BabyAI regenerates the whole layout
    const int red_balls = TagRedBallTargets(g);
    return red_balls > 1 ? kGoToAMission : kGoToTheMission;
  }
}

}  // namespace mira::env
