// mira: PPO with utility-shaped advantages from an evolving memory graph (MIRA), its baselines,
// and the grid worlds they run on. Exit codes: 0 ok, 1 runtime error, 2 usage or config error.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "cli.h"
#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/version.h"

namespace mira::app {

bool UseColor(const GlobalOptions& global) {
  if (global.color == "always") return true;
  if (global.color == "never") return false;
  const char* no_color = std::getenv("NO_COLOR");
  if (no_color && *no_color) return false;
  return ::isatty(STDERR_FILENO) == 1;
}

namespace {

void SetUpLogging(const GlobalOptions& global) {
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>(
      UseColor(global) ? spdlog::color_mode::always : spdlog::color_mode::never);
  auto logger = std::make_shared<spdlog::logger>("mira", sink);
  logger->set_pattern("[%H:%M:%S] [%^%l%$] %v");
  logger->set_level(spdlog::level::from_str(global.log_level));
  spdlog::set_default_logger(logger);
}

void PrintError(const std::string& message) {
  std::fprintf(stderr, "mira: error: %s\n", message.c_str());
}

}  // namespace
}  // namespace mira::app

int main(int argc, char** argv) {
  using namespace mira;
  app::GlobalOptions global;
  global.argv.assign(argv, argv + argc);

  CLI::App cli{
      "mira: reinforcement learning with limited LLM guidance (MIRA: PPO shaped by a "
      "memory graph of trajectory segments and subgoals)",
      "mira"};
  cli.set_version_flag("--version", core::VersionLine(), "Print the version and exit");
  cli.require_subcommand(1);
  cli.fallthrough();
  cli.add_option("--log-level", global.log_level, "Log detail on stderr")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  cli.add_option("--progress", global.progress,
                 "Progress display: auto (bar on a terminal, plain lines otherwise), bar, plain, "
                 "none")
      ->check(CLI::IsMember({"auto", "bar", "plain", "none"}))
      ->capture_default_str();
  cli.add_option("--color", global.color, "Colour on stderr (auto honours NO_COLOR)")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();

  app::VerbRun run;
  app::RegisterTrain(cli, global, run);
  app::RegisterConfig(cli, global, run);
  app::RegisterEnvs(cli, global, run);
  app::RegisterEval(cli, global, run);
  app::RegisterBench(cli, global, run);
  app::RegisterGraph(cli, global, run);
  app::RegisterPrior(cli, global, run);
  app::RegisterCache(cli, global, run);
  app::RegisterReport(cli, global, run);
  app::RegisterSweep(cli, global, run);
  app::RegisterLlm(cli, global, run);
  app::RegisterVersion(cli, global, run);

  try {
    cli.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return cli.exit(e);  // --help, --version: printed to stdout
  } catch (const CLI::ParseError& e) {
    cli.exit(e);
    return app::kExitUsage;
  }

  app::SetUpLogging(global);
  try {
    return run ? run() : app::kExitUsage;
  } catch (const core::ConfigError& e) {
    app::PrintError(e.what());
    return app::kExitUsage;
  } catch (const core::UsageError& e) {
    app::PrintError(e.what());
    return app::kExitUsage;
  } catch (const core::InternalError& e) {
    app::PrintError(std::string(e.what()) + " (this is a bug in mira; please report it)");
    return app::kExitRuntime;
  } catch (const std::exception& e) {
    app::PrintError(e.what());
    return app::kExitRuntime;
  }
}
