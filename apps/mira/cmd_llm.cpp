// mira llm probe: asks the server a config names a few small questions and prints what it can
// do for that config (lib/mira/llm/probe.h); exit 1 when it cannot serve the config as set.
#include <cstdio>
#include <memory>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/experiment/experiment.h"
#include "mira/llm/probe.h"
#include "mira/methods/llm_setup.h"

namespace mira::app {
namespace {

struct ProbeArgs {
  std::string config;
  std::vector<std::string> sets;
};

int RunProbe(const ProbeArgs& a) {
  const experiment::Experiment x = experiment::LoadExperiment(a.config, a.sets);
  if (x.llm.provider != experiment::ProviderKind::kOpenAi) {
    const bool simulated = x.llm.provider == experiment::ProviderKind::kSimulated;
    std::printf(
        "llm.provider is %s: %s, so there is no server to probe (set llm.provider: openai and "
        "llm.base_url to probe one)\n",
        simulated ? "simulated" : "replay",
        simulated ? "the built-in simulated teacher answers without a network"
                  : "answers come from the cache (llm.cache_dir) alone");
    return kExitOk;
  }
  const llm::OpenAiOptions options = methods::OpenAiOptionsFor(x);
  llm::ProbeReport report;
  try {
    report = llm::ProbeServer(options, methods::ClientOptionsFor(x));
  } catch (const core::ConfigError& e) {
    throw x.config.ErrorAt("llm.api_key_env", e.what());  // the key variable is unset
  }
  const std::string text = llm::FormatProbe(report, options.base_url);
  std::fwrite(text.data(), 1, text.size(), stdout);
  return report.Servable() ? kExitOk : kExitRuntime;
}

}  // namespace

void RegisterLlm(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* llm = app.add_subcommand("llm", "LLM servers: probe what one can do for a config");
  llm->require_subcommand(1);
  auto args = std::make_shared<ProbeArgs>();
  CLI::App* probe = llm->add_subcommand(
      "probe",
      "Ask the config's server (llm.base_url, llm.model) a few small questions and print what "
      "it supports: reachable, model, token-limit field, temperature, log-probs, n, seed, speed, "
      "and the screening a run would use; exit 1 when it cannot serve the config as set");
  probe->add_option("config", args->config, "Experiment config (YAML)")->required();
  probe->add_option("--set", args->sets, "Override a config key: key.path=value (repeatable)");
  probe->callback([args, &run] { run = [args] { return RunProbe(*args); }; });
}

}  // namespace mira::app
