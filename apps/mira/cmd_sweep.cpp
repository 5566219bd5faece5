// mira sweep SWEEP.yaml --emit jobs|slurm: one `mira train ... --resume` line per run of a
// sweep file, or a Slurm array batch script running them (lib/mira/run/sweep.h).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/run/sweep.h"

namespace mira::app {
namespace {

namespace fs = std::filesystem;

struct SweepArgs {
  std::string file;
  std::string emit = "jobs";
  std::string mira;
  std::string out;
  std::vector<std::string> sbatch;
  std::string log_dir = "slurm-logs";
  int cpus = 2;
  int seeds = 0;
  std::vector<std::string> sets;
  std::string runs_root;
};

// This executable's own path, for the job lines.
std::string SelfPath() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("mira") : self.string();
}

int RunSweep(const SweepArgs& a) {
  const run::Sweep sweep = run::LoadSweep(a.file, {a.seeds, a.sets, a.runs_root});
  const std::vector<std::string> lines =
      run::JobCommands(sweep, a.mira.empty() ? SelfPath() : a.mira);
  std::string text;
  if (a.emit == "jobs") {
    for (const std::string& l : lines) text += l + "\n";
  } else {
    const fs::path logs = fs::absolute(a.log_dir);
    text = run::SlurmScript(sweep, lines, fs::current_path(), a.sbatch, logs, a.cpus);
  }
  if (a.out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    core::WriteFileAtomic(a.out, text);
    std::fprintf(stderr, "wrote %s: %zu job(s) of sweep '%s'\n", a.out.c_str(), lines.size(),
                 sweep.name.c_str());
  }
  if (a.emit == "slurm") core::CreateDirectories(fs::absolute(a.log_dir));
  return kExitOk;
}

}  // namespace

void RegisterSweep(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  auto args = std::make_shared<SweepArgs>();
  CLI::App* cmd = app.add_subcommand(
      "sweep", "Expand a sweep file into `mira train --resume` jobs, or a Slurm array script");
  cmd->add_option("sweep", args->file, "Sweep file (YAML: base, seeds, set, grid, variants)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--emit", args->emit, "jobs: one command per line; slurm: an sbatch script")
      ->check(CLI::IsMember({"jobs", "slurm"}))
      ->capture_default_str();
  cmd->add_option("--seeds", args->seeds, "Seeds 0..N-1 instead of the sweep file's")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--set", args->sets,
                  "An override for every run, after everything the sweep file sets (its set, "
                  "variants and grid: the command line wins; repeatable), e.g. "
                  "--set train.total_frames=300000");
  cmd->add_option("--runs-root", args->runs_root, "Instead of the sweep file's runs_root");
  cmd->add_option("--mira", args->mira, "The mira command the jobs run (default: this binary)");
  cmd->add_option("-o,--output", args->out, "Write here (atomically) instead of stdout");
  cmd->add_option("--sbatch", args->sbatch,
                  "slurm: an extra #SBATCH option, e.g. --sbatch=--partition=cpu (repeatable)");
  cmd->add_option("--log-dir", args->log_dir, "slurm: folder for the tasks' output")
      ->capture_default_str();
  cmd->add_option("--cpus-per-task", args->cpus, "slurm: CPUs per task (match `threads`)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->callback([args, &run] { run = [args] { return RunSweep(*args); }; });
}

}  // namespace mira::app
