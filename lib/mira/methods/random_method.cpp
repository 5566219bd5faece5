// Uniform random actions: the floor every method must beat.
#include "mira/core/blob.h"
#include "mira/core/rng.h"
#include "mira/env/vec_env.h"
#include "mira/methods/method.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"

namespace mira::methods {

namespace {

// Uniform random actions over the VecEnv: the floor every method must beat.
class RandomPolicy final : public Method {
 public:
  explicit RandomPolicy(const experiment::Experiment& x)
      : envs_(MakeVecEnv(x)),
        rng_(core::DeriveSeed(x.seed, "policy")),
        batch_(x.train.batch_size),
        actions_(envs_.NumEnvs()) {
    envs_.ResetAll();
  }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats&) override {
    const int n = envs_.NumEnvs();
    const int num_actions = envs_.NumActions();
    int64_t steps = 0;
    while (steps < batch_) {
      for (int i = 0; i < n; ++i) actions_[i] = static_cast<int>(rng_.UniformInt(0, num_actions));
      envs_.Step(actions_);
      steps += n;
      const auto ends = envs_.Ends();
      for (int i = 0; i < n; ++i) {
        if (ends[i].finished) finished.push_back(ends[i].Record(i));
      }
    }
    return steps;
  }

  std::string SaveState() const override {
    core::BlobWriter w("miraRND1", 1);
    for (uint64_t word : rng_.GetState()) w.U64(word);
    w.String(envs_.GetState().Serialize());
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, "miraRND1", 1, "random-policy state");
    core::Rng::State rng{};
    for (uint64_t& word : rng) word = in.U64();
    const env::VecEnvState envs = env::VecEnvState::Parse(in.String());
    in.ExpectEnd();
    envs_.SetState(envs);
    rng_.SetState(rng);
  }

 private:
  env::VecEnv envs_;
  core::Rng rng_;
  int64_t batch_;
  std::vector<int> actions_;
};

}  // namespace

std::unique_ptr<Method> MakeRandom(const experiment::Experiment& x) {
  return std::make_unique<RandomPolicy>(x);
}

}  // namespace mira::methods
