// mira train CONFIG: runs an experiment into its run folder.
#include <spdlog/spdlog.h>

#include <csignal>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/run_dir.h"
#include "mira/methods/llm_setup.h"
#include "mira/run/resources.h"
#include "mira/run/train.h"
#include "progress.h"

namespace mira::app {
namespace fs = std::filesystem;

namespace {

// Set by the first SIGINT/SIGTERM: training stops after the current iteration, the run stays
// resumable. A second signal kills the process as usual (SA_RESETHAND).
std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop.store(true); }

void InstallSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = OnSignal;
  action.sa_flags = SA_RESETHAND;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

struct TrainArgs {
  std::string config;
  std::vector<std::string> sets;
  std::string run_dir;
  std::string runs_root = "runs";
  bool resume = false;
  bool overwrite = false;
};

int RunTrain(const TrainArgs& args, const GlobalOptions& global) {
  const experiment::Experiment x = experiment::LoadExperiment(args.config, args.sets);
  const bool explicit_dir = !args.run_dir.empty();
  const fs::path dir_path =
      explicit_dir ? fs::path(args.run_dir) : experiment::DefaultRunDir(x, args.runs_root);
  const core::RunOpenMode mode = args.overwrite ? core::RunOpenMode::kOverwrite
                                 : args.resume  ? core::RunOpenMode::kResume
                                                : core::RunOpenMode::kNew;
  // The LLM settings (the key variable, the cache, prompt files) and the memory the rollout
  // buffers need are checked before the run folder is made: a failed check leaves no folder for
  // the next try to call an unfinished run, and a run too large for the machine is refused with
  // the numbers instead of ending in std::bad_alloc. A finished run that --resume leaves as it
  // is asks nothing and allocates nothing.
  if (!(args.resume && core::InspectRunDir(dir_path) == core::RunState::kFinished)) {
    methods::CheckLlmSetup(x);
    run::CheckTrainingMemory(x);
  }
  core::RunDir dir = core::RunDir::Open(dir_path, mode);
  run::CheckSameConfig(x, dir);  // a resumed or finished run must have this config
  if (dir.Finished()) {
    spdlog::info(
        "run {} is already finished with this config; nothing to do (--overwrite "
        "starts it again)",
        dir_path.string());
    return kExitOk;
  }
  spdlog::info("{} run {} ({} on {}, seed {})", dir.Resuming() ? "resuming" : "starting",
               dir_path.string(), x.method, x.env.name, x.seed);
  // RUNS_ROOT/latest names the run started last (wherever its folder is), so a bare `mira eval`
  // evaluates it.
  const fs::path latest = fs::path(args.runs_root) / "latest";
  try {
    core::CreateDirectories(args.runs_root);
    core::ReplaceSymlink(dir_path.is_absolute() ? dir_path : fs::relative(dir_path, args.runs_root),
                         latest);
  } catch (const std::exception& e) {  // core::RuntimeError, or filesystem_error from relative()
    spdlog::warn("{} does not point at this run ({}); give `mira eval` its folder", latest.string(),
                 e.what());
  }

  TerminalProgress progress(global.progress);
  run::TrainOptions options;
  options.argv = global.argv;
  options.stop = &g_stop;
  options.progress = &progress;
  InstallSignalHandlers();
  const run::TrainOutcome outcome = run::Train(x, dir, options);
  if (outcome.status == run::TrainOutcome::Status::kInterrupted) {
    progress.Finish(outcome.last, "interrupted (resume with --resume)");
    return kExitInterrupted;
  }
  progress.Finish(outcome.last, "done");
  spdlog::info("wrote {}", dir_path.string());
  return kExitOk;
}

}  // namespace

void RegisterTrain(CLI::App& app, const GlobalOptions& global, VerbRun& run) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* cmd = app.add_subcommand("train", "Train a method on an experiment config");
  cmd->add_option("config", args->config, "Experiment config (YAML)")->required();
  cmd->add_option("--set", args->sets, "Override a config key: key.path=value (repeatable)");
  auto* dir = cmd->add_option("--run-dir", args->run_dir,
                              "Run folder (default: RUNS_ROOT/<experiment>/<variant>/seed<k>)");
  cmd->add_option("--runs-root", args->runs_root, "Folder that holds the run folders")
      ->capture_default_str()
      ->excludes(dir);
  cmd->footer(
      "RUNS_ROOT/latest points at the run started last, also one given with --run-dir, so a "
      "bare `mira eval` evaluates it. A folder that holds files but no meta.json written by "
      "mira is never used, not even with --overwrite. --resume on a finished run does nothing "
      "when its config is the same and is refused (exit 2, naming the keys) when it differs.");
  auto* resume = cmd->add_flag("--resume", args->resume,
                               "Continue an unfinished run (a finished one is left as it is)");
  cmd->add_flag("--overwrite", args->overwrite, "Delete an existing run folder's contents first")
      ->excludes(resume);
  cmd->callback(
      [args, &global, &run] { run = [args, &global] { return RunTrain(*args, global); }; });
}

}  // namespace mira::app
