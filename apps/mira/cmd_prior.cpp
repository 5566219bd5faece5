// mira prior build: asks the offline prompts of a config (its llm.* keys, its first
// llm.offline_queries training levels), screens the answers and writes the prior graph file.
#include <cstdio>
#include <memory>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/experiment/experiment.h"
#include "mira/llm/offline.h"
#include "mira/memory/graph_file.h"
#include "mira/methods/llm_setup.h"

namespace mira::app {
namespace {

struct PriorArgs {
  std::string config;
  std::vector<std::string> sets;
  std::string out;
  std::string calls;
};

int RunBuild(const PriorArgs& a) {
  const experiment::Experiment x = experiment::LoadExperiment(a.config, a.sets);
  if (x.method != "mira")
    throw core::UsageError(a.config + ": method is '" + x.method + "', not mira");
  if (x.llm.offline_queries <= 0) {
    throw x.config.ErrorAt("llm.offline_queries", "0: no offline prompts to ask");
  }
  auto client = methods::MakeLlmClient(x);
  if (!a.calls.empty()) client->SetCallLog(a.calls);
  llm::OfflineReport report;
  const memory::Graph g = llm::BuildOfflinePrior(x.env, methods::OfflineLevels(x),
                                                 methods::OfflineTemplate(x), *client, &report);
  const std::string json = memory::GraphToJson(g, x.env.name);
  if (a.out.empty()) {
    std::fwrite(json.data(), 1, json.size(), stdout);
  } else {
    memory::SaveGraphFile(a.out, g, x.env.name);
  }
  const auto& c = client->Counters();
  std::fprintf(stderr,
               "%s: %d offline queries (%lld completions, %lld from the cache), %d accepted, "
               "%lld screened out, %lld errors; %d segment(s) (%d dropped, %d step(s) cut) -> "
               "%zu segment(s) after phase splitting\n",
               a.out.empty() ? "prior" : a.out.c_str(), report.queries,
               static_cast<long long>(c.completions), static_cast<long long>(c.cache_hits),
               report.accepted, static_cast<long long>(c.screened_out),
               static_cast<long long>(c.errors), report.segments, report.segments_dropped,
               report.steps_cut, g.Segments().size());
  return kExitOk;
}

}  // namespace

void RegisterPrior(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("prior", "Offline LLM priors: build");
  cmd->require_subcommand(1);
  auto args = std::make_shared<PriorArgs>();
  CLI::App* build = cmd->add_subcommand(
      "build", "Ask a config's offline prompts and write the prior graph (JSON)");
  build->add_option("config", args->config, "Experiment config (method mira)")
      ->required()
      ->check(CLI::ExistingFile);
  build->add_option("--set", args->sets, "Config override key.path=value (repeatable)");
  build->add_option("-o,--output", args->out, "Write here instead of stdout");
  build->add_option("--calls", args->calls, "Append every request to this JSON-lines log");
  build->callback([args, &run] { run = [args] { return RunBuild(*args); }; });
}

}  // namespace mira::app
