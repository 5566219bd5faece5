// What the verbs share: global options, the verb registry, exit codes.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "mira/env/env.h"

namespace mira::app {

// Exit codes of the mira binary.
inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntime = 1;  // something failed while running
inline constexpr int kExitUsage = 2;    // bad command line or config
inline constexpr int kExitInterrupted = 130;

// Flags every verb understands.
struct GlobalOptions {
  std::string log_level = "info";
  std::string progress = "auto";  // auto|bar|plain|none
  std::string color = "auto";     // auto|always|never
  std::vector<std::string> argv;  // the whole command line, for meta.json
};

// Refuses an env name the registry does not have, naming the argument the user gave (a verb's
// ENV positional, not the config key it becomes).
inline void RequireKnownEnv(const std::string& name, const std::string& verb) {
  if (env::FindEnv(name) != nullptr) return;
  std::string known;
  for (const env::EnvDescription& d : env::ListEnvs())
    known += (known.empty() ? "" : ", ") + d.name;
  throw core::UsageError(verb + ": unknown env '" + name + "' (known: " + known +
                         "; see `mira envs list`)");
}

// A verb's body, run after parsing; returns the exit code.
using VerbRun = std::function<int()>;

// Each cmd_<verb>.cpp adds its subcommand and sets `run` to its body.
void RegisterTrain(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterConfig(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterEnvs(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterVersion(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterEval(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterBench(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterGraph(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterPrior(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterCache(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterReport(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterSweep(CLI::App& app, const GlobalOptions& global, VerbRun& run);
void RegisterLlm(CLI::App& app, const GlobalOptions& global, VerbRun& run);

// True when colour should be used on stderr (--color, NO_COLOR, and whether stderr is a TTY).
bool UseColor(const GlobalOptions& global);

}  // namespace mira::app
