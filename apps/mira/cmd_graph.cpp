// mira graph: memory graph files: a readable summary (show), GraphViz (dot), size and
// composition over a run's snapshots (stats), and oracle priors from the env's shortest plans.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli.h"
#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/run_files.h"
#include "mira/experiment/experiment.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/oracle.h"
#include "mira/memory/segments.h"

namespace mira::app {
namespace {

namespace fs = std::filesystem;

// Writes `text` to `out` atomically, or to stdout when `out` is empty.
void Emit(const std::string& text, const std::string& out) {
  if (out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    core::WriteFileAtomic(out, text);
  }
}

struct GraphShowArgs {
  std::string file;
  std::string config;
  std::vector<std::string> sets;
};

// The file is read as training reads memory.init (the same parser: every field known, typed and
// in range); with a config, also checked as training then checks it (the env must be the
// config's, every segment replayed on its level) and shown as training would use it.
int RunGraphShow(const GraphShowArgs& a) {
  memory::GraphFile g = memory::LoadGraphFile(a.file);
  if (!a.config.empty()) {
    const experiment::Experiment x = experiment::LoadExperiment(a.config, a.sets);
    if (g.env != x.env.name) {
      throw core::ConfigError(a.file + ": a graph for env '" + g.env +
                              "', the experiment trains on '" + x.env.name + "' (" + a.config +
                              ")");
    }
    memory::PrepareGraph(g.graph, x.env, a.file);
  }
  Emit(memory::GraphSummary(g.graph, g.env), "");
  return kExitOk;
}

struct DotArgs {
  std::string file;
  std::string out;
  uint64_t level = 0;
  bool has_level = false;  // --level given
  std::string subgoal;
};

int RunDot(const DotArgs& a) {
  const memory::GraphFile g = memory::LoadGraphFile(a.file);
  memory::DotOptions options;
  if (a.has_level) options.level = a.level;
  options.subgoal = a.subgoal;
  Emit(memory::GraphToDot(g.graph, options), a.out);
  return kExitOk;
}

int RunStats(const std::string& run_dir, const std::string& out) {
  const fs::path dir = core::RunFolder(run_dir).MemoryDir();
  if (!fs::is_directory(dir)) {
    throw core::UsageError(run_dir + ": no memory/ folder (is it a MIRA run folder?)");
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("graph_", 0) == 0 && entry.path().extension() == ".json") {
      files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw core::RuntimeError(dir.string() + ": no graph snapshots (graph_*.json)");
  const std::vector<std::string> columns = {
      "iteration",   "total_timesteps",  "episode_clock",   "goals",     "segments",
      "offline_llm", "online_llm",       "agent",           "levels",    "mean_confidence",
      "mean_r_hat",  "offline_llm_used", "online_llm_used", "agent_used"};
  std::string text;
  for (size_t i = 0; i < columns.size(); ++i) text += (i ? "," : "") + columns[i];
  text += "\n";
  for (const fs::path& f : files) {
    const memory::GraphFile g = memory::LoadGraphFile(f);
    const memory::SnapshotInfo& info = g.snapshot;
    int64_t by_source[3] = {0, 0, 0};
    int64_t used[3] = {0, 0, 0};  // of those, segments that have contributed utility
    double c = 0, r = 0;
    std::vector<uint64_t> levels;
    for (const memory::Segment& s : g.graph.Segments()) {
      ++by_source[static_cast<int>(s.source)];
      if (s.accesses > 0) ++used[static_cast<int>(s.source)];
      c += s.confidence;
      r += s.r_hat;
      if (s.level) levels.push_back(*s.level);
    }
    std::sort(levels.begin(), levels.end());
    levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
    const double n = static_cast<double>(std::max<size_t>(1, g.graph.Segments().size()));
    text += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", info.iteration,
                        info.total_timesteps, g.graph.EpisodeClock(), g.graph.Goals().size(),
                        g.graph.Segments().size(), by_source[0], by_source[1], by_source[2],
                        levels.size(), core::CsvCell(c / n), core::CsvCell(r / n), used[0], used[1],
                        used[2]);
  }
  Emit(text, out);
  return kExitOk;
}

struct OracleArgs {
  std::string config;
  std::vector<std::string> sets;
  std::string out;
  std::string levels = "train";
  int from_stage = 0;
  double confidence = 1.0;
};

int RunOracle(const OracleArgs& a) {
  const experiment::Experiment x = experiment::LoadExperiment(a.config, a.sets);
  memory::OracleOptions o;
  o.from_stage = a.from_stage;
  o.confidence = a.confidence;
  const auto& levels = a.levels == "train" ? x.train_levels : x.unseen_levels;
  const memory::Graph g = memory::OraclePrior(x.env, levels, o);
  Emit(memory::GraphToJson(g, x.env.name), a.out);
  if (!a.out.empty()) {
    std::fprintf(stderr, "%s: %zu goal(s) and subgoal(s), %zu segment(s) over %zu level(s)\n",
                 a.out.c_str(), g.Goals().size(), g.Segments().size(), levels.size());
  }
  return kExitOk;
}

}  // namespace

void RegisterGraph(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("graph", "Memory graph files: show, dot, stats, oracle");
  cmd->require_subcommand(1);

  auto show_args = std::make_shared<GraphShowArgs>();
  CLI::App* show = cmd->add_subcommand(
      "show",
      "A readable summary of a graph file, checked as training checks memory.init (unknown "
      "fields are refused)");
  show->add_option("file", show_args->file, "Graph file (JSON)")
      ->required()
      ->check(CLI::ExistingFile);
  show->add_option("--config", show_args->config,
                   "Also check it against this experiment, as training does: its env, and every "
                   "segment replayed on its level")
      ->check(CLI::ExistingFile);
  show->add_option("--set", show_args->sets, "Config override key.path=value (repeatable)");
  show->callback([show_args, &run] { run = [show_args] { return RunGraphShow(*show_args); }; });

  auto dot_args = std::make_shared<DotArgs>();
  CLI::App* dot = cmd->add_subcommand("dot", "The graph as GraphViz DOT (render: dot -Tpng)");
  dot->add_option("file", dot_args->file, "Graph file (JSON)")
      ->required()
      ->check(CLI::ExistingFile);
  dot->add_option("-o,--output", dot_args->out, "Write here instead of stdout");
  CLI::Option* dot_level =
      dot->add_option("--level", dot_args->level,
                      "Only the segments of this level seed (and those of any level)")
          ->check(CLI::NonNegativeNumber);
  dot->add_option("--subgoal", dot_args->subgoal,
                  "Only the segments serving this goal or subgoal (its id, e.g. k1, or its text)");
  dot->footer(fmt::format(
      "More than {} segments (after --level and --subgoal) are drawn grouped: one node per "
      "(subgoal, level) with its segment count, sources and ranges of c, r_hat and length, in a "
      "grid per subgoal; --level or --subgoal draws fewer, each on its own.",
      memory::DotOptions{}.max_segment_nodes));
  dot->callback([dot_args, dot_level, &run] {
    dot_args->has_level = dot_level->count() > 0;
    run = [dot_args] { return RunDot(*dot_args); };
  });

  auto run_dir = std::make_shared<std::string>();
  auto stats_out = std::make_shared<std::string>();
  CLI::App* stats = cmd->add_subcommand(
      "stats", "Size and composition of a run's graph over training (its snapshots), as CSV");
  stats->add_option("run_dir", *run_dir, "Run folder")->required()->check(CLI::ExistingDirectory);
  stats->add_option("-o,--output", *stats_out, "Write here instead of stdout");
  stats->callback([=, &run] { run = [=] { return RunStats(*run_dir, *stats_out); }; });

  auto oracle_args = std::make_shared<OracleArgs>();
  CLI::App* oracle = cmd->add_subcommand(
      "oracle",
      "A prior graph from the env's own shortest plans on a config's levels (an accurate "
      "teacher's answer; not a language model)");
  oracle->add_option("config", oracle_args->config, "Experiment config (env and levels)")
      ->required()
      ->check(CLI::ExistingFile);
  oracle->add_option("--set", oracle_args->sets, "Config override key.path=value (repeatable)");
  oracle->add_option("-o,--output", oracle_args->out, "Write here instead of stdout");
  oracle->add_option("--levels", oracle_args->levels, "Levels: train or unseen")
      ->check(CLI::IsMember({"train", "unseen"}))
      ->capture_default_str();
  oracle
      ->add_option("--from-stage", oracle_args->from_stage,
                   "First plan stage with segments (DoorKey: 2 = from the key pickup on)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  oracle->add_option("--confidence", oracle_args->confidence, "Confidence c of every segment")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  oracle->callback(
      [oracle_args, &run] { run = [oracle_args] { return RunOracle(*oracle_args); }; });
}

}  // namespace mira::app
