// Sweeps (`mira sweep SWEEP.yaml --emit jobs|slurm`): a base experiment config, overrides for
// every run, a grid (cartesian product) and/or a list of named variants, and seeds; each run
// becomes one `mira train ... --resume` command. Run folders are idempotent, so re-running a
// sweep's commands skips finished runs and resumes unfinished ones. Runs go to
// <runs_root>/<sweep name>/<variant>/seed<k> (unless `set` gives `experiment`).
//
//   sweep: q4_online_budget        # name (default: the file name without .yaml)
//   base: ../doorkey.yaml          # relative to the sweep file
//   runs_root: runs/paper          # optional, default "runs"
//   seeds: [0, 1, 2]               # or a count: 3 (seeds 0, 1, 2)
//   set: {train.total_frames: 1000000}
//   variants:                      # optional: named override sets
//     - {name: ppo, set: {method: ppo}}
//     - {name: mira}
//   grid:                          # optional: every combination of these values
//     llm.online_budget: [0, 10, 20]
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace mira::run {

struct SweepJob {
  // The run folder's variant: the variant's name, then <key>-<value> for each grid key (the
  // key without its section: "ppo_online_budget-10", "xi.start-0.1"); characters a name cannot
  // hold become '_'.
  std::string variant;
  unsigned long long seed = 0;
  std::vector<std::string> sets;  // --set key=value, in order (variant and seed last)
};

struct Sweep {
  std::string name;
  std::filesystem::path base;  // as written, resolved against the sweep file's folder
  std::string runs_root = "runs";
  std::vector<SweepJob> jobs;  // variants in order, seeds within each
};

// Changes to a sweep from the command line (`mira sweep --seeds N --set k=v`), e.g. a smaller
// budget for a laptop.
struct SweepOverrides {
  int seeds = 0;                  // > 0: seeds 0..seeds-1 instead of the file's
  std::vector<std::string> sets;  // key=value for every run, after everything the file sets
                                  // (set, variants, grid): the command line wins
  std::string runs_root;          // not empty: instead of the file's runs_root
};

// Reads and checks a sweep file; every job's config is loaded once to catch a bad key or value
// before anything runs. Throws core::ConfigError naming the file, line and key.
Sweep LoadSweep(const std::filesystem::path& file, const SweepOverrides& overrides = {});

// One shell command line per job: `<mira> train <base> --set ... --runs-root <root> --resume
// --progress none`, every word shell-quoted where needed.
std::vector<std::string> JobCommands(const Sweep& sweep, const std::string& mira);

// A Slurm array batch script running job line $SLURM_ARRAY_TASK_ID from the embedded list,
// from `workdir`, with extra `#SBATCH` options (e.g. "--partition=gpu") and logs in `log_dir`.
std::string SlurmScript(const Sweep& sweep, const std::vector<std::string>& commands,
                        const std::filesystem::path& workdir,
                        const std::vector<std::string>& sbatch_options,
                        const std::filesystem::path& log_dir, int cpus_per_task);

// `word` quoted for a POSIX shell when it holds anything but [A-Za-z0-9_./=:,+@%-].
std::string ShellQuote(const std::string& word);

}  // namespace mira::run
