// mira config: validates a config and prints it fully resolved, or prints the schema.
#include <cstdio>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/experiment/experiment.h"

namespace mira::app {

namespace {

struct ConfigArgs {
  std::string config;
  std::vector<std::string> sets;
  bool schema = false;
};

int RunConfig(const ConfigArgs& args) {
  if (args.schema) {
    std::fputs(experiment::ExperimentSchema().Describe().c_str(), stdout);
    return kExitOk;
  }
  if (args.config.empty()) throw core::UsageError("config: give a CONFIG file or --schema");
  const experiment::Experiment x = experiment::LoadExperiment(args.config, args.sets);
  std::fputs(x.config.ToYaml().c_str(), stdout);
  return kExitOk;
}

}  // namespace

void RegisterConfig(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  auto args = std::make_shared<ConfigArgs>();
  CLI::App* cmd = app.add_subcommand(
      "config", "Validate a config and print it fully resolved (defaults included), as YAML");
  auto* file = cmd->add_option("config", args->config, "Experiment config (YAML)");
  cmd->add_option("--set", args->sets, "Override a config key: key.path=value (repeatable)");
  cmd->add_flag("--schema", args->schema,
                "Print every key with its type, default, range and description")
      ->excludes(file);
  cmd->callback([args, &run] { run = [args] { return RunConfig(*args); }; });
}

}  // namespace mira::app
