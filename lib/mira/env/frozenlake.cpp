#include "mira/env/frozenlake.h"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mira/core/check.h"
#include "mira/env/declarations.h"

namespace mira::env {
namespace {

constexpr const char* kMap4[] = {"SFFF", "FHFH", "FFFH", "HFFG"};
constexpr const char* kMap8[] = {"SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF",
                                 "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"};

bool IsEnd(char letter) { return letter == 'G' || letter == 'H'; }

}  // namespace

EnvDescription FrozenLakeDescription() {
  EnvDescription d;
  d.name = "frozenlake";
  d.reference = "FrozenLake-v1 (map_name 4x4 / 8x8)";
  d.summary = "cross the frozen lake to the goal without falling into a hole";
  d.num_actions = kNumFrozenLakeActions;
  d.obs_modes = {ObsMode::kIndex};
  d.params = {{"size", "8", "4 or 8", "map side (the standard Gymnasium maps)"},
              {"slippery", "true", "true or false", "1/3 intended, 1/3 each perpendicular"},
              {"max_steps", "0", ">= 0",
               "0 = 100 for 4x4, 200 for 8x8 (FrozenLake8x8-v1's limit; Gymnasium's "
               "FrozenLake-v1 would use 100 even for 8x8)"}};
  d.action_names = {"left", "down", "right", "up"};
  d.action_words = {{"0", "move left", "go left", "west"},
                    {"1", "move down", "go down", "south"},
                    {"2", "move right", "go right", "east"},
                    {"3", "move up", "go up", "north"}};
  d.has_direction = false;
  d.grid_world = false;
  d.legend = "S start, F frozen, H hole, G goal; [ ] the agent";
  d.resolve = [](EnvParams& p) {
    if (p.size == 0) p.size = 8;
    if (p.size != 4 && p.size != 8) SizeError(p, "4 or 8");
    if (p.max_steps == 0) p.max_steps = p.size == 4 ? 100 : 200;
  };
  d.make = [](const EnvParams& p) -> std::unique_ptr<Env> {
    return std::make_unique<FrozenLakeEnv>(p);
  };
  d.make_deterministic = [](EnvParams& p) { p.slippery = false; };
  return d;
}

std::span<const char* const> FrozenLakeMap(int side) {
  if (side == 4) return kMap4;
  if (side == 8) return kMap8;
  throw std::invalid_argument("FrozenLake has maps of side 4 and 8, not " + std::to_string(side));
}

FrozenLakeEnv::FrozenLakeEnv(const EnvParams& params)
    : params_(ResolveParams(params)), side_(params_.size), map_(FrozenLakeMap(side_)) {
  // Gymnasium's table: from S/F the executed move is (a-1)%4, a, (a+1)%4 when slippery (the
  // perpendicular ones with (1 - 1/3) / 2, the intended one with 1/3), else a; moves off the
  // board stay put; entering G pays 1; G and H end the episode and self-loop.
  const double intended = 1.0 / 3.0;
  const double perpendicular = (1.0 - intended) / 2.0;
  for (int s = 0; s < NumStates(); ++s) {
    const int row = s / side_;
    const int col = s % side_;
    for (int a = 0; a < kNumFrozenLakeActions; ++a) {
      auto& list = table_[s][a];
      uint8_t& n = num_outcomes_[s][a];
      n = 0;
      if (IsEnd(Letter(s))) {
        list[n++] = {1.0, s, 0.0, true};
        continue;
      }
      auto move = [&](int b, double prob) {
        int r = row;
        int c = col;
        if (b == kLakeLeft) c = std::max(c - 1, 0);
        if (b == kLakeDown) r = std::min(r + 1, side_ - 1);
        if (b == kLakeRight) c = std::min(c + 1, side_ - 1);
        if (b == kLakeUp) r = std::max(r - 1, 0);
        const int next = r * side_ + c;
        const char letter = Letter(next);
        list[n++] = {prob, next, letter == 'G' ? 1.0 : 0.0, IsEnd(letter)};
      };
      if (params_.slippery) {
        move((a + 3) % 4, perpendicular);
        move(a, intended);
        move((a + 1) % 4, perpendicular);
      } else {
        move(a, 1.0);
      }
    }
  }
  Reset(0);
  episode_index_ = 0;  // the construction-time level is not an episode of the stream
}

void FrozenLakeEnv::Reset(uint64_t level_seed) {
  const uint64_t episode_seed = core::DeriveSeed(level_seed, "frozenlake.slip", episode_index_);
  rng_.Seed(dynamics_stream_ == 0
                ? episode_seed
                : core::DeriveSeed(episode_seed, "frozenlake.stream", dynamics_stream_));
  ++episode_index_;
  state_ = 0;
  step_count_ = 0;
  done_ = false;
  last_prob_ = 1.0;
}

StepResult FrozenLakeEnv::Step(int action) {
  MIRA_CHECK(!done_, "Step after the episode ended: call Reset first");
  MIRA_CHECK(action >= 0 && action < kNumFrozenLakeActions, "FrozenLake action out of range");
  const auto& list = table_[state_][action];
  const int n = num_outcomes_[state_][action];
  int pick = 0;
  if (n > 1) {
    // Gymnasium's categorical_sample: the first entry whose cumulative probability exceeds u.
    const double u = rng_.UniformDouble();
    double cumulative = 0.0;
    pick = n - 1;
    for (int i = 0; i < n; ++i) {
      cumulative += list[i].prob;
      if (cumulative > u) {
        pick = i;
        break;
      }
    }
  }
  const FrozenLakeOutcome& o = list[pick];
  state_ = o.next_state;
  last_prob_ = o.prob;
  ++step_count_;
  StepResult result;
  result.reward = o.reward;
  result.terminated = o.terminated;
  result.truncated = step_count_ >= params_.max_steps;
  done_ = result.terminated || result.truncated;
  return result;
}

void FrozenLakeEnv::WriteObs(ObsMode mode, uint8_t* out) const {
  MIRA_CHECK(mode == ObsMode::kIndex, "FrozenLake has only the index observation");
  out[0] = static_cast<uint8_t>(state_);
}

std::string FrozenLakeEnv::Ascii() const {
  std::string text;
  for (int row = 0; row < side_; ++row) {
    for (int col = 0; col < side_; ++col) {
      const bool here = row * side_ + col == state_;
      text.push_back(here ? '[' : ' ');
      text.push_back(map_[row][col]);
      text.push_back(here ? ']' : ' ');
    }
    text.push_back('\n');
  }
  return text;
}

std::unique_ptr<Env> FrozenLakeEnv::Clone() const { return std::make_unique<FrozenLakeEnv>(*this); }

SymbolicState FrozenLakeEnv::Symbolic() const {
  SymbolicState s;
  s.x = state_ % side_;
  s.y = state_ / side_;
  return s;
}

std::span<const FrozenLakeOutcome> FrozenLakeEnv::Transitions(int state, int action) const {
  MIRA_CHECK(state >= 0 && state < NumStates() && action >= 0 && action < kNumFrozenLakeActions,
             "FrozenLake state or action out of range");
  return {table_[state][action].data(), num_outcomes_[state][action]};
}

void FrozenLakeEnv::SetState(int state, int step_count) {
  if (state < 0 || state >= NumStates() || step_count < 0) {
    throw std::invalid_argument("FrozenLake state out of range");
  }
  state_ = state;
  step_count_ = step_count;
  done_ = IsEnd(Letter(state)) || step_count_ >= params_.max_steps;
}

std::string FrozenLakeEnv::PlaceAgent(const SymbolicState& s) {
  if (s.x < 0 || s.y < 0 || s.x >= side_ || s.y >= side_) {
    return fmt::format("cell ({}, {}) is outside the {}x{} lake", s.x, s.y, side_, side_);
  }
  const int state = s.y * side_ + s.x;
  if (Letter(state) == 'H' || Letter(state) == 'G') {
    return fmt::format("cell ({}, {}) is a {}, where no step starts", s.x, s.y,
                       Letter(state) == 'H' ? "hole" : "goal");
  }
  SetState(state, 0);
  return "";
}

}  // namespace mira::env
