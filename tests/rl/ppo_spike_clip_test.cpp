// Spike clipping: nn::SpikeLimit against a brute-force median of the last norms, its checkpoint
// round trip, and PpoAgent cutting exactly the updates above the limit.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "mira/core/error.h"
#include "mira/core/rng.h"
#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/optim.h"
#include "mira/rl/ppo.h"

namespace mira {
namespace {

// The median of the last `window` values of norms[0..count), by sorting a copy.
double BruteMedian(const std::vector<double>& norms, size_t count, size_t window) {
  const size_t from = count > window ? count - window : 0;
  std::vector<double> last(norms.begin() + static_cast<std::ptrdiff_t>(from),
                           norms.begin() + static_cast<std::ptrdiff_t>(count));
  std::sort(last.begin(), last.end());
  const size_t n = last.size();
  return n % 2 == 1 ? last[n / 2] : 0.5 * (last[n / 2 - 1] + last[n / 2]);
}

std::vector<double> SpreadNorms(int n, uint64_t seed) {
  core::Rng rng(seed);
  std::vector<double> out;
  for (int i = 0; i < n; ++i) out.push_back(std::exp(4.0 * rng.UniformDouble() - 2.0));
  return out;
}

}  // namespace

TEST_CASE("the spike limit is its multiple of the median of the last window of norms",
          "[nn][spike]") {
  const std::vector<double> norms = SpreadNorms(300, 11);
  for (const int window : {7, 10, 25, 100}) {
    CAPTURE(window);
    nn::SpikeLimit limit(2.5, window);
    const size_t needed = std::min<size_t>(nn::SpikeLimit::kMinNorms, window);
    for (size_t i = 0; i < norms.size(); ++i) {
      CAPTURE(i);
      if (i < needed) {
        CHECK(limit.Limit() == 0.0);  // too few norms to know the usual size
      } else {
        CHECK(limit.Limit() == Approx(2.5 * BruteMedian(norms, i, window)).epsilon(1e-12));
      }
      limit.Record(norms[i]);
      CHECK(limit.Count() == static_cast<int>(std::min<size_t>(i + 1, window)));
    }
  }
  nn::SpikeLimit off(0.0, 10);
  for (const double v : norms) off.Record(v);
  CHECK(off.Limit() == 0.0);
}

TEST_CASE("a spike limit restored from its norms continues as the original", "[nn][spike]") {
  const std::vector<double> norms = SpreadNorms(120, 12);
  for (const size_t cut : {size_t{5}, size_t{20}, size_t{57}}) {
    CAPTURE(cut);
    nn::SpikeLimit a(3.0, 20);
    for (size_t i = 0; i < cut; ++i) a.Record(norms[i]);
    const std::vector<double> saved = a.Norms();
    CHECK(saved.size() == std::min<size_t>(cut, 20));
    CHECK(saved.back() == norms[cut - 1]);  // oldest first, newest last
    nn::SpikeLimit b(3.0, 20);
    b.Restore(saved);
    for (size_t i = cut; i < norms.size(); ++i) {
      CHECK(b.Limit() == a.Limit());
      a.Record(norms[i]);
      b.Record(norms[i]);
    }
    CHECK(b.Norms() == a.Norms());
  }
  nn::SpikeLimit small(3.0, 4);
  CHECK_THROWS_WITH(small.Restore(std::vector<double>(5, 1.0)),
                    Catch::Contains("5 gradient norms saved for a window of 4"));
  CHECK_THROWS_AS(small.Restore(std::vector<double>{1.0, -1.0}), core::RuntimeError);
  CHECK_THROWS_AS(small.Restore(std::vector<double>{std::nan("")}), core::RuntimeError);
}

namespace {

env::VecEnv SmallDoorKey() {
  env::EnvParams params;
  params.name = "doorkey";
  params.size = 5;
  params.max_steps = 40;
  return env::VecEnv(params, env::ObsMode::kSymbolic, 8, {0, 1, 2, 3}, 1);
}

rl::PpoOptions SpikeOptions(double multiple) {
  rl::PpoOptions options;
  options.batch_mode = rl::BatchMode::kFragments;
  options.batch_size = 128;
  options.epochs = 2;
  options.minibatch_size = 32;  // 8 updates per iteration
  options.grad_spike_clip = multiple;
  options.grad_spike_window = 12;
  return options;
}

std::vector<float> ParamsOf(const rl::PpoAgent& agent) {
  const auto p = agent.Network().Params();
  return {p.begin(), p.end()};
}

nn::ActorCriticSpec SpecFor(const env::VecEnv& envs) {
  nn::ActorCriticSpec spec;
  spec.num_actions = envs.NumActions();
  return spec;
}

// A PPO agent on its own small DoorKey VecEnv.
struct Agent {
  Agent(const rl::PpoOptions& options, uint64_t seed)
      : envs(SmallDoorKey()), ppo(options, SpecFor(envs), envs, seed) {}
  rl::PpoIterationStats Iterate() { return ppo.Iterate(finished); }
  env::VecEnv envs;
  rl::PpoAgent ppo;
  std::vector<env::Episode> finished;
};

}  // namespace

TEST_CASE("PPO's spike clip cuts the updates above the limit and leaves the others as they were",
          "[rl][ppo][spike]") {
  Agent off(SpikeOptions(0.0), 5);
  // A limit far above every norm: no update is cut, so training is the unclipped one bit for bit.
  Agent high(SpikeOptions(1e9), 5);
  // A limit below every norm: every update once the limit is known (after 10 norms) is cut.
  Agent low(SpikeOptions(1e-6), 5);
  int low_clipped = 0, updates = 0;
  for (int it = 0; it < 3; ++it) {
    const rl::PpoIterationStats a = off.Iterate();
    const rl::PpoIterationStats b = high.Iterate();
    const rl::PpoIterationStats c = low.Iterate();
    CHECK(a.clipped_updates == 0);
    CHECK(b.clipped_updates == 0);
    CHECK(b.grad_norm == a.grad_norm);
    low_clipped += c.clipped_updates;
    updates += c.minibatch_updates;
  }
  CHECK(updates == 24);
  CHECK(low_clipped == updates - nn::SpikeLimit::kMinNorms);
  CHECK(ParamsOf(high.ppo) == ParamsOf(off.ppo));
  CHECK(ParamsOf(low.ppo) != ParamsOf(off.ppo));
}

TEST_CASE("with a fixed clip and a spike clip the lower limit cuts", "[rl][ppo][spike]") {
  const auto clipped = [](double max_grad_norm, double multiple) {
    rl::PpoOptions options = SpikeOptions(multiple);
    options.max_grad_norm = max_grad_norm;
    Agent agent(options, 5);
    int n = 0;
    for (int it = 0; it < 3; ++it) n += agent.Iterate().clipped_updates;
    return n;
  };
  CHECK(clipped(1e-6, 1e9) == 24);                              // the fixed clip, from the first
  CHECK(clipped(1e9, 1e-6) == 24 - nn::SpikeLimit::kMinNorms);  // the spike limit, once known
  CHECK(clipped(1e9, 1e9) == 0);
}

TEST_CASE("a PPO agent with a spike clip resumes from its state as if never stopped",
          "[rl][ppo][spike]") {
  // Multiple 1.1: some updates above the recent median are cut, some are not, so the resumed
  // agent's limits must come from the saved norms to match.
  Agent a(SpikeOptions(1.1), 9);
  for (int it = 0; it < 2; ++it) a.Iterate();
  const std::string state = a.ppo.SaveState();
  Agent b(SpikeOptions(1.1), 123);
  b.ppo.LoadState(state);
  int clipped = 0;
  for (int it = 0; it < 3; ++it) {
    const rl::PpoIterationStats sa = a.Iterate();
    const rl::PpoIterationStats sb = b.Iterate();
    CHECK(sb.clipped_updates == sa.clipped_updates);
    CHECK(sb.grad_norm == sa.grad_norm);
    clipped += sa.clipped_updates;
  }
  CHECK(clipped > 0);
  CHECK(clipped < 24);
  CHECK(ParamsOf(b.ppo) == ParamsOf(a.ppo));
  // A state whose window holds more norms than this agent's window is refused.
  rl::PpoOptions narrow = SpikeOptions(1.1);
  narrow.grad_spike_window = 4;
  Agent c(narrow, 9);
  CHECK_THROWS_WITH(c.ppo.LoadState(state),
                    Catch::Contains("12 gradient norms saved for a window of 4"));
}

}  // namespace mira
