// The experiment's ppo.* keys reach the PPO agent's options (PpoOptionsFrom), each one.
#include <catch2/catch.hpp>

#include "mira/methods/ppo_method.h"
#include "support/experiment.h"

namespace mira::methods {
namespace {

TEST_CASE("the ppo keys reach the PPO agent's options", "[methods][ppo]") {
  test::TempDir dir;
  const experiment::Experiment x = test::LoadExperimentText(
      dir, "method: ppo\nenv:\n  name: doorkey\n  num_envs: 4\n",
      {"ppo.epochs=3", "ppo.minibatch_size=32", "ppo.kl_stop=0.04", "ppo.max_grad_norm=0.7",
       "ppo.grad_spike_clip=3.5", "ppo.grad_spike_window=40", "ppo.clip=0.2",
       "ppo.entropy_coef=0.02", "ppo.value_clip=0.1", "ppo.adam_eps=1e-5", "threads=2"});
  const rl::PpoOptions o = PpoOptionsFrom(x);
  CHECK(o.epochs == 3);
  CHECK(o.minibatch_size == 32);
  CHECK(o.kl_stop == 0.04);
  CHECK(o.max_grad_norm == 0.7);
  CHECK(o.grad_spike_clip == 3.5);
  CHECK(o.grad_spike_window == 40);
  CHECK(o.loss.clip == 0.2);
  CHECK(o.loss.entropy_coef == 0.02);
  CHECK(o.loss.value_clip == 0.1);
  CHECK(o.adam.eps == 1e-5);
  CHECK(o.threads == 2);
  // Unset: spike clipping off, over a window of 100 updates.
  const rl::PpoOptions d =
      PpoOptionsFrom(test::LoadExperimentText(dir, "method: ppo\nenv:\n  name: doorkey\n"));
  CHECK(d.grad_spike_clip == 0.0);
  CHECK(d.grad_spike_window == 100);
}

}  // namespace
}  // namespace mira::methods
