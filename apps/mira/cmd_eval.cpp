// mira eval: plays a trained policy on level seeds (unseen by default) and reports its return
// and success rate with 95% intervals.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "cli.h"
#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/hash.h"
#include "mira/core/run_files.h"
#include "mira/experiment/methods.h"
#include "mira/methods/method.h"
#include "mira/methods/registry.h"
#include "mira/report/report.h"
#include "mira/report/stats.h"
#include "mira/rl/evaluate.h"
#include "mira/run/train.h"

namespace mira::app {
namespace fs = std::filesystem;

namespace {

struct EvalArgs {
  std::string run_dir;
  std::string runs_root = "runs";
  std::string checkpoint = "last";
  std::string seeds = "unseen";
  int episodes = 0;  // 0 = eval.episodes
  bool greedy = false;
};

// The level seeds `which` names: unseen, train, or a range A-B.
std::vector<uint64_t> Levels(const experiment::Experiment& x, const std::string& which) {
  if (which == "unseen") return x.unseen_levels;
  if (which == "train") return x.train_levels;
  const size_t dash = which.find('-');
  if (dash != std::string::npos && dash > 0) {
    try {
      size_t used_a = 0, used_b = 0;
      const uint64_t a = std::stoull(which.substr(0, dash), &used_a);
      const uint64_t b = std::stoull(which.substr(dash + 1), &used_b);
      if (used_a == dash && used_b == which.size() - dash - 1 && a <= b && b - a < 10'000'000) {
        std::vector<uint64_t> out;
        for (uint64_t s = a; s <= b; ++s) out.push_back(s);
        return out;
      }
    } catch (const std::exception&) {
    }
  }
  throw core::UsageError("--seeds: expected unseen, train or a range A-B, got '" + which + "'");
}

// The checkpoint's part of an evaluation's protocol: last or best (also when given as the run's
// own file), else file-<stem>-<first 8 hex digits of its SHA-256>.
std::string CheckpointName(const fs::path& run, const std::string& asked, const fs::path& file) {
  if (asked == "last" || asked == "best") return asked;
  std::error_code ec;
  for (const char* own : {"last", "best"}) {
    if (fs::equivalent(file, core::RunFolder(run).Checkpoint(own), ec)) return own;
  }
  std::string stem = file.stem().string();
  for (char& c : stem) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '-') c = '-';
  }
  const std::string hash = fs::exists(file, ec) ? core::Sha256Hex(core::ReadFile(file)) : "";
  return "file-" + stem + (hash.empty() ? "" : "-" + hash.substr(0, 8));
}

int RunEval(const EvalArgs& args) {
  const fs::path run =
      args.run_dir.empty() ? fs::path(args.runs_root) / "latest" : fs::path(args.run_dir);
  const core::RunFolder folder(run);
  if (!fs::exists(folder.Config())) {
    throw core::UsageError("no run at " + run.string() +
                           " (expected its config.yaml); give a RUN_DIR or train first");
  }
  const experiment::Experiment x = experiment::LoadExperiment(folder.Config(), {});
  rl::EvalOptions options;
  options.episodes = args.episodes > 0 ? args.episodes : x.eval.episodes;
  options.greedy = args.greedy || x.eval.greedy;
  options.seed = x.seed;
  const std::vector<uint64_t> levels = Levels(x, args.seeds);
  fs::path checkpoint = args.checkpoint;
  if (args.checkpoint == "last" || args.checkpoint == "best") {
    checkpoint = folder.Checkpoint(args.checkpoint);
  }
  // A checkpoint that cannot be read: its error, and the run's other checkpoint when that one
  // reads (a damaged last.ckpt beside an intact best.ckpt).
  const auto read = [&](const auto& load) {
    try {
      return load();
    } catch (const core::RuntimeError& e) {
      const auto other = run::OtherIntactCheckpoint(run, checkpoint, x.config.Hash());
      if (!other) throw;
      throw core::RuntimeError(fmt::format(
          "{}; {} is intact (iteration {}, {} frames): evaluate it with --checkpoint {}", e.what(),
          other->path.string(), other->info.iterations, other->info.total_timesteps, other->name));
    }
  };
  std::vector<env::Episode> episodes;
  run::CheckpointInfo info;
  const experiment::Evaluation kind = experiment::DescribeMethod(x.method).evaluation;
  std::string blob;
  if (kind == experiment::Evaluation::kPlans) {
    // Nothing learned: the LLM's plans are executed on the levels (answers from the cache when
    // it holds them); the frames reported are those the run had reached.
    if (fs::exists(checkpoint)) info = read([&] { return run::ReadCheckpointInfo(checkpoint); });
  } else {
    if (!fs::exists(checkpoint)) throw core::UsageError("no checkpoint " + checkpoint.string());
    blob = read([&] { return run::LoadPolicyBlob(checkpoint, x.config.Hash()); });
    info = run::ReadCheckpointInfo(checkpoint);
  }
  episodes = methods::EvaluateRun(x, run, blob, levels, options);

  // One row per episode, written atomically.
  std::string csv = "episode,level,return,length,success,terminated,truncated\n";
  double sum = 0, sum_sq = 0;
  int wins = 0;
  for (size_t i = 0; i < episodes.size(); ++i) {
    const auto& e = episodes[i];
    csv += fmt::format("{},{},{},{},{},{},{}\n", i + 1, e.level, core::CsvCell(e.episode_return),
                       e.length, e.Success() ? 1 : 0, e.terminated ? 1 : 0, e.truncated ? 1 : 0);
    sum += e.episode_return;
    sum_sq += e.episode_return * e.episode_return;
    wins += e.Success() ? 1 : 0;
  }
  // Every protocol (levels, episodes, greedy/sampled, checkpoint) has its own file, so one
  // evaluation never replaces another of a different kind (mira report picks one protocol).
  report::EvalProtocol protocol;
  protocol.seeds = args.seeds == "unseen" || args.seeds == "train"
                       ? args.seeds
                       : fmt::format("{}-{}", levels.front(), levels.back());
  protocol.episodes = options.episodes;
  protocol.mode = report::DefaultEvalProtocol(x.method, options.episodes, options.greedy).mode;
  protocol.checkpoint = CheckpointName(run, args.checkpoint, checkpoint);
  core::CreateDirectories(folder.EvalDir());
  const fs::path out = folder.EvalDir() / protocol.FileName(info.total_timesteps);
  core::WriteFileAtomic(out, csv);

  const double n = static_cast<double>(episodes.size());
  const double mean = sum / n;
  const double var = n > 1 ? std::max(0.0, (sum_sq - n * mean * mean) / (n - 1)) : 0.0;
  const double half = 1.96 * std::sqrt(var / n);
  const double p = wins / n;
  const report::Interval wilson = report::WilsonInterval(wins, n);
  const std::string on = args.seeds == "unseen" || args.seeds == "train"
                             ? fmt::format("{} {} levels", levels.size(), args.seeds)
                             : fmt::format("{} levels (seeds {})", levels.size(), args.seeds);
  std::printf(
      "eval %s: %d episodes (%s) on %s at %lld frames: return %.3f +- %.3f, "
      "success %.1f%% [%.1f%%, %.1f%%] (95%% intervals)\n",
      run.string().c_str(), static_cast<int>(n),
      kind == experiment::Evaluation::kPlans ? "LLM plans"
      : options.greedy                       ? "greedy"
                                             : "sampled",
      on.c_str(), static_cast<long long>(info.total_timesteps), mean, half, 100 * p,
      100 * wilson.low, 100 * wilson.high);
  spdlog::info("wrote {}", out.string());
  return kExitOk;
}

}  // namespace

void RegisterEval(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a trained policy on level seeds");
  cmd->add_option("run_dir", args->run_dir, "Run folder (default: RUNS_ROOT/latest)");
  cmd->add_option("--runs-root", args->runs_root, "Folder holding the runs")->capture_default_str();
  cmd->add_option("--checkpoint", args->checkpoint, "last, best or a checkpoint file")
      ->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "unseen, train or a range A-B")->capture_default_str();
  cmd->add_option("--episodes", args->episodes, "Episodes (default: the config's eval.episodes)")
      ->check(CLI::Range(1, 10'000'000));
  cmd->add_flag("--greedy", args->greedy, "Take the most likely action instead of sampling");
  cmd->footer(
      "Writes RUN_DIR/eval/<seeds>_<episodes>ep_<sampled|greedy|plans>_<checkpoint>_<frames>.csv "
      "(e.g. eval/unseen_100ep_sampled_last_1000448.csv): every protocol has its own file, so a "
      "greedy 20-episode evaluation never replaces a sampled 100-episode one. `mira report` uses "
      "the protocol a plain `mira eval --seeds unseen` writes unless told otherwise (--eval).");
  cmd->callback([args, &run] { run = [args] { return RunEval(*args); }; });
}

}  // namespace mira::app
