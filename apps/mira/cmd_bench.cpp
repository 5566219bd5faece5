// mira bench: throughput measurements (never a timed test).
#include <fmt/format.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <thread>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/rng.h"
#include "mira/core/sys.h"
#include "mira/env/env.h"
#include "mira/methods/experiment.h"
#include "mira/methods/method.h"
#include "mira/methods/train.h"

namespace mira::app {

namespace {

struct BenchEnvArgs {
  std::string name;
  std::vector<std::string> sets;
  std::string obs = "auto";
  int64_t steps = 20'000'000;
  int threads = 1;
};

// Steps one env with uniform random actions, writing the observation every step and resetting
// onto the next level seed when an episode ends. Returns the checksum of what it saw, so the
// compiler cannot drop the observation writes.
uint64_t RandomSteps(const env::EnvParams& params, env::ObsMode mode, int64_t steps,
                     uint64_t seed) {
  auto e = env::MakeEnv(params);
  core::Rng rng(seed);
  std::vector<uint8_t> obs(env::ObsSize(mode));
  uint64_t level = seed;
  uint64_t checksum = 0;
  e->Reset(level);
  const int num_actions = e->NumActions();
  for (int64_t t = 0; t < steps; ++t) {
    const env::StepResult r = e->Step(static_cast<int>(rng.UniformInt(0, num_actions)));
    if (r.terminated || r.truncated) e->Reset(++level);
    e->WriteObs(mode, obs.data());
    checksum += obs[static_cast<size_t>(t) % obs.size()];
  }
  return checksum;
}

int RunBenchEnv(const BenchEnvArgs& args) {
  RequireKnownEnv(args.name, "mira bench env");
  const methods::Experiment x = methods::EnvOnlyExperiment(args.name, args.sets, args.obs);

  const int64_t per_thread = std::max<int64_t>(1, args.steps / args.threads);
  std::vector<uint64_t> checksums(args.threads);
  const double t0 = core::MonotonicSeconds();
  std::vector<std::thread> workers;
  for (int i = 0; i < args.threads; ++i) {
    workers.emplace_back([&, i] {
      checksums[i] = RandomSteps(x.env, x.obs, per_thread, core::DeriveSeed(1, "bench", i));
    });
  }
  for (auto& w : workers) w.join();
  const double seconds = core::MonotonicSeconds() - t0;
  uint64_t checksum = 0;
  for (uint64_t c : checksums) checksum ^= c;
  const double total = static_cast<double>(per_thread) * args.threads;
  std::printf(
      "bench env %s (size %d, max_steps %d) obs %s: %.3fM steps/s with %d thread%s "
      "(%.0f steps in %.2f s; checksum %llu)\n",
      x.env.name.c_str(), x.env.size, x.env.max_steps, env::ObsModeName(x.obs),
      total / seconds / 1e6, args.threads, args.threads == 1 ? "" : "s", total, seconds,
      static_cast<unsigned long long>(checksum));
  return kExitOk;
}

struct BenchTrainArgs {
  std::string config;
  std::vector<std::string> sets;
  int iterations = 10;
  int warmup = 1;
};

// End-to-end training throughput: the method's own iterations, no run folder written.
int RunBenchTrain(const BenchTrainArgs& args) {
  const methods::Experiment x = methods::LoadExperiment(args.config, args.sets);
  auto method = methods::MakeMethod(x);
  // Methods that ask an LLM before training do it into a scratch folder, removed afterwards.
  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() / ("mira-bench-" + std::to_string(::getpid()));
  for (const char* sub : {"memory", "llm"}) core::CreateDirectories(scratch / sub);
  method->Begin(scratch, false);
  std::error_code ec;
  std::filesystem::remove_all(scratch, ec);
  std::vector<methods::EpisodeRecord> finished;
  for (int i = 0; i < args.warmup; ++i) {
    methods::IterationStats stats;
    method->Iterate(finished, stats);
  }
  int64_t frames = 0;
  double rollout = 0, update = 0;
  const double t0 = core::MonotonicSeconds();
  for (int i = 0; i < args.iterations; ++i) {
    methods::IterationStats stats;
    frames += method->Iterate(finished, stats);
    rollout += stats.rollout_seconds;
    update += stats.update_seconds;
  }
  const double seconds = core::MonotonicSeconds() - t0;
  std::printf(
      "bench train %s (%s on %s, obs %s, %lld threads): %.0f frames/s end to end "
      "(%lld frames in %.2f s over %d iterations; rollout %.0f%%, update %.0f%%)\n",
      args.config.c_str(), x.method.c_str(), x.env.name.c_str(), env::ObsModeName(x.obs),
      static_cast<long long>(x.config.Int("threads")), frames / seconds,
      static_cast<long long>(frames), seconds, args.iterations,
      seconds > 0 ? 100 * rollout / seconds : 0.0, seconds > 0 ? 100 * update / seconds : 0.0);
  return kExitOk;
}

}  // namespace

void RegisterBench(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("bench", "Measure throughput");
  cmd->require_subcommand(1);
  auto args = std::make_shared<BenchEnvArgs>();
  CLI::App* env_cmd =
      cmd->add_subcommand("env",
                          "Environment steps per second with random actions, resets included, the "
                          "observation written every step");
  env_cmd->add_option("env", args->name, "Environment name (see `mira envs list`)")->required();
  env_cmd->add_option("--set", args->sets, "An env parameter: size=5 or env.size=5 (repeatable)");
  env_cmd->add_option("--obs", args->obs, "Observation written every step")
      ->check(CLI::IsMember({"auto", "symbolic", "rgb", "index"}))
      ->capture_default_str();
  env_cmd->add_option("--steps", args->steps, "Steps in total (split over the threads)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 40))
      ->capture_default_str();
  env_cmd->add_option("--threads", args->threads, "Threads, one env each")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  env_cmd->callback([args, &run] { run = [args] { return RunBenchEnv(*args); }; });

  auto train_args = std::make_shared<BenchTrainArgs>();
  CLI::App* train_cmd = cmd->add_subcommand(
      "train", "End-to-end training frames per second (rollout + update) and the split");
  train_cmd->add_option("config", train_args->config, "Experiment config (YAML)")->required();
  train_cmd->add_option("--set", train_args->sets, "Override a config key (repeatable)");
  train_cmd->add_option("--iterations", train_args->iterations, "Iterations to time")
      ->check(CLI::Range(1, 1'000'000))
      ->capture_default_str();
  train_cmd->add_option("--warmup", train_args->warmup, "Iterations run first, untimed")
      ->check(CLI::Range(0, 1'000'000))
      ->capture_default_str();
  train_cmd->callback(
      [train_args, &run] { run = [train_args] { return RunBenchTrain(*train_args); }; });
}

}  // namespace mira::app
