// mira bench: throughput measurements (never a timed test).
#include <fmt/format.h>
#include <unistd.h>

#if defined(__AVX512F__) || defined(__FMA__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/rng.h"
#include "mira/core/run_files.h"
#include "mira/core/sys.h"
#include "mira/env/env.h"
#include "mira/experiment/experiment.h"
#include "mira/methods/method.h"
#include "mira/nn/actor_critic.h"
#include "mira/run/resources.h"
#include "mira/run/train.h"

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
  const experiment::Experiment x = experiment::EnvOnlyExperiment(args.name, args.sets, args.obs);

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

// Fused multiply-adds on as many independent registers as hide the FMA latency, for `seconds`:
// the GFLOP/s one thread can reach (2 per lane per FMA). The vectors are the target's widest
// (as the network's kernels use them); without FMA instructions a multiply and an add.
double FmaPeakGflops(double seconds) {
#if defined(__AVX512F__)
  using V = __m512;
  const auto fma = [](V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); };
  const auto splat = [](float x) { return _mm512_set1_ps(x); };
  constexpr int kLanes = 16;
#elif defined(__FMA__)
  using V = __m256;
  const auto fma = [](V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); };
  const auto splat = [](float x) { return _mm256_set1_ps(x); };
  constexpr int kLanes = 8;
#else
  typedef float V __attribute__((vector_size(16)));
  const auto fma = [](V a, V b, V c) { return a * b + c; };
  const auto splat = [](float x) { return V{x, x, x, x}; };
  constexpr int kLanes = 4;
#endif
  constexpr int kChains = 12;
  constexpr int kRepeat = 1 << 16;
  V acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = splat(1.0f + 0.001f * static_cast<float>(i));
  // x -> x * m + a with m < 1 stays finite and never denormal.
  const V m = splat(0.999999f), a = splat(1e-6f);
  int64_t rounds = 0;
  const double t0 = core::MonotonicSeconds();
  double elapsed = 0.0;
  do {
    for (int r = 0; r < kRepeat; ++r) {
      for (int i = 0; i < kChains; ++i) acc[i] = fma(acc[i], m, a);
    }
    ++rounds;
    elapsed = core::MonotonicSeconds() - t0;
  } while (elapsed < seconds);
  float sink = 0.0f;
  for (int i = 0; i < kChains; ++i) {
    float lanes[kLanes];
    std::memcpy(lanes, &acc[i], sizeof(lanes));
    sink += lanes[0];
  }
  volatile float keep = sink;  // the loop's result is used
  (void)keep;
  return 2.0 * kLanes * kChains * static_cast<double>(kRepeat) * static_cast<double>(rounds) /
         elapsed / 1e9;
}

// The peak of one thread and of `threads` threads at once.
std::pair<double, double> MeasurePeak(int threads, double seconds) {
  const double one = FmaPeakGflops(seconds);
  std::vector<double> each(static_cast<size_t>(threads));
  std::vector<std::thread> workers;
  for (int i = 0; i < threads; ++i) {
    workers.emplace_back([&, i] { each[static_cast<size_t>(i)] = FmaPeakGflops(seconds); });
  }
  for (auto& w : workers) w.join();
  double all = 0.0;
  for (double g : each) all += g;
  return {one, all};
}

const char* VectorName() {
#if defined(__AVX512F__)
  return "AVX-512 FMA";
#elif defined(__FMA__)
  return "AVX2 FMA";
#else
  return "128-bit vectors, multiply and add";
#endif
}

struct BenchPeakArgs {
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  double seconds = 1.0;
};

int RunBenchPeak(const BenchPeakArgs& a) {
  const auto [one, all] = MeasurePeak(a.threads, a.seconds);
  std::printf("bench peak: fp32 %s: %.1f GFLOP/s on 1 thread, %.1f GFLOP/s on %d threads at once\n",
              VectorName(), one, all, a.threads);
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
  const experiment::Experiment x = experiment::LoadExperiment(args.config, args.sets);
  run::CheckTrainingMemory(x);
  // The peak first: once the method exists, its thread pool's idle workers share the cores.
  const int threads = x.threads;
  const double peak_all = MeasurePeak(threads, 0.5).second;
  auto method = methods::MakeMethod(x);
  // Methods that ask an LLM before training do it into a scratch folder, removed afterwards.
  const std::filesystem::path scratch =
      std::filesystem::temp_directory_path() / ("mira-bench-" + std::to_string(::getpid()));
  const core::RunFolder folder(scratch);
  for (const std::filesystem::path& sub : {folder.MemoryDir(), folder.LlmDir()}) {
    core::CreateDirectories(sub);
  }
  method->Begin(folder, false);
  std::error_code ec;
  std::filesystem::remove_all(scratch, ec);
  std::vector<env::Episode> finished;
  for (int i = 0; i < args.warmup; ++i) {
    methods::IterationStats stats;
    method->Iterate(finished, stats);
  }
  int64_t frames = 0;
  double rollout = 0, update = 0;
  rl::PpoIterationStats::TimeSplit split;
  const double t0 = core::MonotonicSeconds();
  for (int i = 0; i < args.iterations; ++i) {
    methods::IterationStats stats;
    frames += method->Iterate(finished, stats);
    rollout += stats.rollout_seconds;
    update += stats.update_seconds;
    split += stats.time;
  }
  const double seconds = core::MonotonicSeconds() - t0;
  // What the network's arithmetic asks per frame: one rollout forward, then per epoch a forward
  // and a backward (about twice the forward) of every sample. PPO-based methods only.
  const nn::ActorCritic net(methods::ModelSpec(x), 1);
  const double epochs = static_cast<double>(x.ppo.epochs);
  const double flops_per_frame = net.ForwardFlops() * (1.0 + 3.0 * epochs);
  const double fps = frames / seconds;
  const double achieved = flops_per_frame * fps / 1e9;
  std::printf(
      "bench train %s (%s on %s, obs %s, %lld threads): %.0f frames/s end to end "
      "(%lld frames in %.2f s over %d iterations; rollout %.0f%%, update %.0f%%)\n",
      args.config.c_str(), x.method.c_str(), x.env.name.c_str(), env::ObsModeName(x.obs),
      static_cast<long long>(x.threads), frames / seconds, static_cast<long long>(frames), seconds,
      args.iterations, seconds > 0 ? 100 * rollout / seconds : 0.0,
      seconds > 0 ? 100 * update / seconds : 0.0);
  if (split.rollout_forward + split.backward > 0) {
    const double known = split.Total();
    const auto pct = [&](double v) { return 100.0 * v / seconds; };
    std::printf(
        "  time: rollout forward %.1f%%, env steps %.1f%%, advantages and shaping %.1f%%, "
        "minibatch gather %.1f%%, update forward and loss %.1f%%, backward %.1f%%, optimizer "
        "%.1f%%, waiting for the other threads' part of a minibatch %.1f%%, the method's own work "
        "%.1f%%\n",
        pct(split.rollout_forward), pct(split.env_steps), pct(split.advantages), pct(split.gather),
        pct(split.update_forward), pct(split.backward), pct(split.optimizer), pct(split.wait),
        pct(std::max(0.0, seconds - known)));
  }
  std::printf(
      "  network: %.2f MFLOP per frame (forward %.3f MFLOP x (1 rollout + 3 x %.0f epochs)); "
      "%.1f GFLOP/s achieved, %.1f%% of the measured fp32 peak of %d thread%s (%.1f GFLOP/s, "
      "%s); the peak allows %.0f frames/s\n",
      flops_per_frame / 1e6, net.ForwardFlops() / 1e6, epochs, achieved,
      100.0 * achieved / peak_all, threads, threads == 1 ? "" : "s", peak_all, VectorName(),
      peak_all * 1e9 / flops_per_frame);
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

  auto peak_args = std::make_shared<BenchPeakArgs>();
  CLI::App* peak_cmd = cmd->add_subcommand(
      "peak", "The machine's fp32 fused multiply-add peak, on one thread and on all at once");
  peak_cmd->add_option("--threads", peak_args->threads, "Threads measured at once")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  peak_cmd->add_option("--seconds", peak_args->seconds, "Seconds per measurement")
      ->check(CLI::Range(0.05, 60.0))
      ->capture_default_str();
  peak_cmd->callback([peak_args, &run] { run = [peak_args] { return RunBenchPeak(*peak_args); }; });

  auto train_args = std::make_shared<BenchTrainArgs>();
  CLI::App* train_cmd = cmd->add_subcommand(
      "train",
      "End-to-end training frames per second (rollout + update) and the split, the network's "
      "FLOP per frame and the share of the measured fp32 peak");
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
