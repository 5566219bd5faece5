// mira envs: the simulators this build has (list), one level as a picture (show), and replays of
// recorded reference episodes through our simulators (replay).
#include <fmt/format.h>

#include <cstdio>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/env/env.h"
#include "mira/env/golden.h"
#include "mira/env/text.h"
#include "mira/experiment/experiment.h"

namespace mira::app {

namespace {

int RunList() {
  for (const auto& e : env::ListEnvs()) {
    std::string modes;
    for (env::ObsMode m : e.obs_modes)
      modes += (modes.empty() ? "" : ", ") + std::string(env::ObsModeName(m));
    std::printf("%s  (%s)\n  %s\n  actions: %d; observations: %s\n", e.name.c_str(),
                e.reference.c_str(), e.summary.c_str(), e.num_actions, modes.c_str());
    for (const auto& p : e.params) {
      std::printf("  env.%s: %s (default %s; allowed %s)\n", p.name.c_str(), p.description.c_str(),
                  p.default_text.c_str(), p.allowed.c_str());
    }
    std::printf("\n");
  }
  return kExitOk;
}

struct ShowArgs {
  std::string name;
  std::vector<std::string> sets;
  uint64_t level = 0;
  bool text = false;
};

int RunShow(const ShowArgs& args) {
  RequireKnownEnv(args.name, "mira envs show");
  const experiment::Experiment x = experiment::EnvOnlyExperiment(args.name, args.sets);
  auto e = env::MakeEnv(x.env);
  e->Reset(args.level);
  std::printf("%s level %llu: %s (max_steps %d)\n%s", x.env.name.c_str(),
              static_cast<unsigned long long>(args.level), e->Mission().c_str(), e->MaxSteps(),
              e->Ascii().c_str());
  // The picture is MiniGrid's own text form (its lava and a south-facing agent are both V), so
  // it says how to read it.
  std::printf("legend: %s\n", env::DescribeEnv(x.env.name).legend.c_str());
  if (args.text) {
    std::printf(
        "\n-- the level in words (offline prompts) --\n%s\n-- the agent's view in words "
        "(online prompts) --\n%s",
        env::DescribeLevel(*e).c_str(), env::DescribeView(*e).c_str());
  }
  return kExitOk;
}

int RunReplay(const std::vector<std::string>& files) {
  int total_failed = 0;
  for (const auto& file : files) {
    const env::ReplayReport report = env::ReplayGoldenFile(file);
    std::printf("%s: %d passed, %d failed\n", file.c_str(), report.passed, report.failed);
    for (const auto& m : report.first_mismatches) {
      std::printf("  %s: step %d, %s: expected %s, got %s\n", m.episode_id.c_str(), m.step,
                  m.field.c_str(), m.expected.c_str(), m.got.c_str());
    }
    total_failed += report.failed;
  }
  return total_failed == 0 ? kExitOk : kExitRuntime;
}

}  // namespace

void RegisterEnvs(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("envs", "The grid-world simulators: list, show, replay");
  cmd->require_subcommand(1);

  CLI::App* list =
      cmd->add_subcommand("list", "Every environment with its parameters and defaults");
  list->callback([&run] { run = [] { return RunList(); }; });

  auto show_args = std::make_shared<ShowArgs>();
  CLI::App* show = cmd->add_subcommand("show", "Print one level as an ASCII picture");
  show->add_option("env", show_args->name, "Environment name (see `mira envs list`)")->required();
  show->add_option("--set", show_args->sets, "An env parameter: size=5 or env.size=5 (repeatable)");
  show->add_option("--level", show_args->level, "Level seed")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  show->add_flag("--text", show_args->text,
                 "Also print the level and the agent's view in words, as LLM prompts get them");
  show->callback([show_args, &run] { run = [show_args] { return RunShow(*show_args); }; });

  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* replay = cmd->add_subcommand(
      "replay", "Replay recorded reference episodes (golden JSONL) through our simulators");
  replay->add_option("files", *files, "Golden .jsonl files")->required()->check(CLI::ExistingFile);
  replay->callback([files, &run] { run = [files] { return RunReplay(*files); }; });
}

}  // namespace mira::app
