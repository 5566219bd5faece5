// mira graph through the real binary: oracle priors for a config's levels, a readable summary,
// GraphViz output, and errors that name the file.
#include <algorithm>
#include <catch2/catch.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "support/process.h"

namespace fs = std::filesystem;
using mira::test::Lines;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

const char* kDoorKeyConfig =
    "experiment: graphs\n"
    "method: ppo\n"
    "env:\n"
    "  name: doorkey\n"
    "  size: 5\n"
    "  train_levels: {count: 6, start: 0}\n"
    "eval:\n"
    "  unseen_levels: {count: 3, start: 900}\n";

// Writes the config and an oracle prior from the key pickup on as prior.json; returns it parsed.
json WriteOracle(const TempDir& dir, const std::vector<std::string>& extra = {}) {
  WriteText(dir / "doorkey.yaml", kDoorKeyConfig);
  std::vector<std::string> args = {"graph", "oracle", "doorkey.yaml", "--from-stage",
                                   "2",     "-o",     "prior.json"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = RunMira(args, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  return json::parse(ReadText(dir / "prior.json"));
}

// `s` in double quotes (built by appending: GCC 12 warns falsely on "\"" + s).
std::string Quoted(const std::string& s) {
  std::string q = "\"";
  q += s;
  q += '"';
  return q;
}

}  // namespace

TEST_CASE("graph oracle writes a prior graph for the config's training levels", "[e2e][graph]") {
  TempDir dir;
  WriteText(dir / "doorkey.yaml", kDoorKeyConfig);
  const auto r = RunMira(
      {"graph", "oracle", "doorkey.yaml", "--from-stage", "2", "-o", "prior.json"}, dir.path());
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.empty());
  const json g = json::parse(ReadText(dir / "prior.json"));
  CHECK(g["format"] == "mira-graph");
  CHECK(g["version"] == 1);
  CHECK(g["env"] == "doorkey");
  CHECK_FALSE(g.contains("iteration"));  // a prior, not a training snapshot
  CHECK_THAT(r.err,
             Catch::Contains("prior.json: " + std::to_string(g["goals"].size()) +
                             " goal(s) and subgoal(s), " + std::to_string(g["segments"].size()) +
                             " segment(s) over 6 level(s)"));

  // One final goal, whose plan lists subgoals the file defines.
  std::set<std::string> ids;
  std::string final_id;
  for (const json& goal : g["goals"]) {
    ids.insert(goal["id"].get<std::string>());
    if (goal.value("final", false)) {
      CHECK(final_id.empty());
      final_id = goal["id"];
    }
  }
  REQUIRE_FALSE(final_id.empty());
  for (const json& goal : g["goals"]) {
    if (!goal.contains("subgoals")) continue;
    for (const json& s : goal["subgoals"]) CHECK(ids.count(s.get<std::string>()) == 1);
  }
  // Segments: on the training levels, from the oracle, each ending a plan phase well.
  std::set<uint64_t> levels, levels_reaching_goal;
  for (const json& s : g["segments"]) {
    INFO(s.dump());
    CHECK(ids.count(s["zeta"].get<std::string>()) == 1);
    CHECK(s["source"] == "offline_llm");
    CHECK(s["confidence"] == 1.0);
    CHECK(s["r_hat"].get<double>() > 0.0);
    CHECK(s["r_hat"].get<double>() <= 1.0);
    CHECK_FALSE(s["steps"].empty());
    const uint64_t level = s["level"].get<uint64_t>();
    CHECK(level < 6);
    levels.insert(level);
    if (s["zeta"] == final_id) levels_reaching_goal.insert(level);
  }
  CHECK(levels.size() == 6);
  // DoorKey-5x5 is always solvable: every level's plan ends at the goal.
  CHECK(levels_reaching_goal.size() == 6);

  // The same graph on stdout without -o; more segments from the first stage on.
  const auto stdout_run =
      RunMira({"graph", "oracle", "doorkey.yaml", "--from-stage", "2"}, dir.path());
  REQUIRE(stdout_run.exit_code == 0);
  CHECK(stdout_run.out == ReadText(dir / "prior.json"));
  const auto all = RunMira({"graph", "oracle", "doorkey.yaml"}, dir.path());
  REQUIRE(all.exit_code == 0);
  CHECK(json::parse(all.out)["segments"].size() > g["segments"].size());
}

TEST_CASE("graph oracle takes unseen levels, a confidence and config overrides", "[e2e][graph]") {
  TempDir dir;
  const json g = WriteOracle(dir, {"--levels", "unseen", "--confidence", "0.5"});
  REQUIRE_FALSE(g["segments"].empty());
  std::set<uint64_t> levels;
  for (const json& s : g["segments"]) {
    CHECK(s["confidence"] == 0.5);
    levels.insert(s["level"].get<uint64_t>());
  }
  CHECK(levels == std::set<uint64_t>{900, 901, 902});
  const auto bigger =
      RunMira({"graph", "oracle", "doorkey.yaml", "--set", "env.size=6"}, dir.path());
  REQUIRE(bigger.exit_code == 0);
  CHECK(bigger.out != RunMira({"graph", "oracle", "doorkey.yaml"}, dir.path()).out);
  // Bad options are usage errors.
  CHECK(RunMira({"graph", "oracle", "doorkey.yaml", "--levels", "some"}, dir.path()).exit_code ==
        2);
  CHECK(RunMira({"graph", "oracle", "doorkey.yaml", "--confidence", "1.5"}, dir.path()).exit_code ==
        2);
  const auto bad_set =
      RunMira({"graph", "oracle", "doorkey.yaml", "--set", "env.size=7"}, dir.path());
  CHECK(bad_set.exit_code == 2);
  CHECK_THAT(bad_set.err, Catch::Contains("env.size"));
}

TEST_CASE("graph show prints the goals and the segment counts", "[e2e][graph]") {
  TempDir dir;
  const json g = WriteOracle(dir);
  const auto r = RunMira({"graph", "show", "prior.json"}, dir.path());
  REQUIRE(r.exit_code == 0);
  const size_t segments = g["segments"].size();
  CHECK_THAT(r.out,
             Catch::StartsWith("memory graph for doorkey: " + std::to_string(g["goals"].size()) +
                               " goal(s) and subgoal(s), " + std::to_string(segments) +
                               " segment(s), episode clock 0\n"));
  // A line per goal and subgoal: its kind, id and text.
  const auto lines = Lines(r.out);
  for (const json& goal : g["goals"]) {
    const std::string kind = goal.value("final", false) ? "  goal " : "  subgoal ";
    const std::string id = goal["id"].get<std::string>() + " ";
    const std::string text = Quoted(goal["text"].get<std::string>());
    INFO(goal.dump());
    CHECK(std::count_if(lines.begin(), lines.end(), [&](const std::string& l) {
            return l.rfind(kind, 0) == 0 && l.find(id) != std::string::npos &&
                   l.find(text) != std::string::npos;
          }) == 1);
  }
  CHECK_THAT(r.out,
             Catch::Contains("segments by source: offline_llm " + std::to_string(segments) + "\n"));
  CHECK_THAT(r.out, Catch::Contains("levels with segments: 6\n"));
  // Counts by (sub)goal add up to the segments.
  std::map<std::string, int> by_zeta;
  for (const json& s : g["segments"]) ++by_zeta[s["zeta"].get<std::string>()];
  std::string expected = "segments by (sub)goal:";
  for (const auto& [zeta, n] : by_zeta) expected += " " + zeta + " " + std::to_string(n);
  CHECK_THAT(r.out, Catch::Contains(expected + "\n"));
  // One table row per segment, after the header.
  const auto header = std::find_if(lines.begin(), lines.end(), [](const std::string& l) {
    return l.find("id  zeta  level") != std::string::npos;
  });
  REQUIRE(header != lines.end());
  CHECK(static_cast<size_t>(lines.end() - header - 1) == segments);
}

TEST_CASE("graph dot writes a digraph with one edge per segment", "[e2e][graph]") {
  TempDir dir;
  const json g = WriteOracle(dir);
  const auto r = RunMira({"graph", "dot", "prior.json"}, dir.path());
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.out, Catch::StartsWith("digraph"));
  CHECK_THAT(r.out, Catch::EndsWith("}\n"));
  // Edges into segment nodes: exactly one per segment, from the (sub)goal it serves.
  // Lines of the form   "<zeta>" -> "s<id>";   (std::regex trips GCC 12's warnings at -O1).
  std::multiset<std::string> edges;
  for (const std::string& line : Lines(r.out)) {
    const size_t arrow = line.find(" -> \"s");
    if (line.rfind("  \"", 0) != 0 || arrow == std::string::npos || line.size() < 3 ||
        line.compare(line.size() - 2, 2, "\";") != 0) {
      continue;
    }
    const std::string from = line.substr(2, arrow - 2);
    const std::string id = line.substr(arrow + 6, line.size() - 2 - (arrow + 6));
    if (from.size() < 2 || from.back() != '"' || id.empty() ||
        id.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    edges.insert(from + " s" + id);
  }
  std::multiset<std::string> expected;
  for (const json& s : g["segments"]) {
    expected.insert(Quoted(s["zeta"].get<std::string>()) + " s" +
                    std::to_string(s["id"].get<uint64_t>()));
  }
  CHECK(edges == expected);
  // Plan edges: goal -> subgoal, one per listed subgoal.
  size_t plan_edges = 0, listed = 0;
  for (const std::string& line : Lines(r.out)) {
    if (line.find(" -> ") != std::string::npos && line.find("[label=") != std::string::npos) {
      ++plan_edges;
    }
  }
  for (const json& goal : g["goals"]) {
    if (goal.contains("subgoals")) listed += goal["subgoals"].size();
  }
  CHECK(plan_edges == listed);
  // -o writes the same text.
  REQUIRE(RunMira({"graph", "dot", "prior.json", "-o", "prior.dot"}, dir.path()).exit_code == 0);
  CHECK(ReadText(dir / "prior.dot") == r.out);
}

TEST_CASE("graph dot --level and --subgoal draw only those segments", "[e2e][graph]") {
  TempDir dir;
  const json g = WriteOracle(dir);
  const auto drawn = [](const std::string& dot) {
    size_t n = 0;
    for (const std::string& line : Lines(dot))
      n += line.find("[shape=ellipse") != std::string::npos;
    return n;
  };
  size_t on_level = 0, serving = 0;
  const std::string zeta = g["segments"][0]["zeta"];
  for (const json& s : g["segments"]) {
    on_level += s["level"] == 3;
    serving += s["zeta"] == zeta;
  }
  REQUIRE(on_level > 0);
  REQUIRE(serving < g["segments"].size());
  const auto level = RunMira({"graph", "dot", "prior.json", "--level", "3"}, dir.path());
  REQUIRE(level.exit_code == 0);
  CHECK(drawn(level.out) == on_level);
  const auto sub = RunMira({"graph", "dot", "prior.json", "--subgoal", zeta}, dir.path());
  REQUIRE(sub.exit_code == 0);
  CHECK(drawn(sub.out) == serving);
  const auto unknown = RunMira({"graph", "dot", "prior.json", "--subgoal", "k99"}, dir.path());
  CHECK(unknown.exit_code == 2);
  CHECK_THAT(unknown.err, Catch::Contains("no goal or subgoal 'k99' in the graph"));
  const auto no_level = RunMira({"graph", "dot", "prior.json", "--level", "777"}, dir.path());
  CHECK(no_level.exit_code == 2);
  CHECK_THAT(no_level.err, Catch::Contains("no segment of level 777"));
  CHECK(RunMira({"graph", "dot", "prior.json", "--level", "-1"}, dir.path()).exit_code == 2);
}

TEST_CASE("graph commands name a missing or bad file and exit non-zero", "[e2e][graph]") {
  TempDir dir;
  for (const char* verb : {"show", "dot"}) {
    INFO(verb);
    const auto missing = RunMira({"graph", verb, "nothere.json"}, dir.path());
    CHECK(missing.exit_code == 2);
    CHECK(missing.out.empty());
    CHECK_THAT(missing.err, Catch::Contains("nothere.json"));
  }
  WriteText(dir / "garbage.json", "this is not json");
  const auto garbage = RunMira({"graph", "show", "garbage.json"}, dir.path());
  CHECK(garbage.exit_code == 1);
  CHECK(garbage.out.empty());
  CHECK_THAT(garbage.err, Catch::Contains("garbage.json: not valid JSON"));

  WriteText(dir / "other.json", "{\"format\": \"something-else\", \"version\": 1}");
  const auto other = RunMira({"graph", "dot", "other.json"}, dir.path());
  CHECK(other.exit_code == 1);
  CHECK(other.out.empty());
  CHECK_THAT(other.err, Catch::Contains("other.json: not a mira graph file"));

  WriteText(dir / "version.json",
            "{\"format\": \"mira-graph\", \"version\": 7, \"env\": \"doorkey\"}");
  const auto version = RunMira({"graph", "show", "version.json"}, dir.path());
  CHECK(version.exit_code == 1);
  CHECK_THAT(version.err, Catch::Contains("version.json: unsupported graph format version 7"));

  WriteText(dir / "env.json", "{\"format\": \"mira-graph\", \"version\": 1, \"env\": \"mars\"}");
  const auto env = RunMira({"graph", "show", "env.json"}, dir.path());
  CHECK(env.exit_code == 1);
  CHECK_THAT(env.err, Catch::Contains("env.json: unknown env 'mars'"));

  // A bad node is named down to the step and field.
  WriteText(dir / "action.json",
            "{\"format\": \"mira-graph\", \"version\": 1, \"env\": \"doorkey\",\n"
            " \"goals\": [{\"id\": \"g0\", \"text\": \"reach the goal\", \"final\": true}],\n"
            " \"segments\": [{\"id\": 4, \"zeta\": \"g0\", \"level\": 0, \"source\": \"agent\",\n"
            "   \"steps\": [[1, 1, 0, \"forward\"], [2, 1, 0, \"jump\"]]}]}\n");
  const auto action = RunMira({"graph", "dot", "action.json"}, dir.path());
  CHECK(action.exit_code == 1);
  CHECK(action.out.empty());
  CHECK_THAT(action.err,
             Catch::Contains("action.json: segment 4, step 2: unknown action \"jump\""));

  WriteText(dir / "zeta.json",
            "{\"format\": \"mira-graph\", \"version\": 1, \"env\": \"doorkey\",\n"
            " \"segments\": [{\"zeta\": \"k9\", \"level\": 0, \"source\": \"agent\",\n"
            "   \"steps\": [[1, 1, 0, \"forward\"]]}]}\n");
  const auto zeta = RunMira({"graph", "show", "zeta.json"}, dir.path());
  CHECK(zeta.exit_code == 1);
  CHECK_THAT(zeta.err, Catch::Contains("zeta.json: segment #1: \"zeta\" names no goal or subgoal"));

  // A misspelled field: show and training refuse it alike (before, both used c = 1).
  json misspelled = WriteOracle(dir);
  misspelled["segments"][0]["confidance"] = 0.2;
  WriteText(dir / "typo.json", misspelled.dump(1));
  const std::string where = "typo.json: segment " +
                            std::to_string(misspelled["segments"][0]["id"].get<int>()) +
                            ": unknown field \"confidance\"; did you mean \"confidence\"?";
  const auto typo = RunMira({"graph", "show", "typo.json"}, dir.path());
  CHECK(typo.exit_code == 1);
  CHECK(typo.out.empty());
  CHECK_THAT(typo.err, Catch::Contains(where));
  const auto typo_train =
      RunMira({"train", "doorkey.yaml", "--set", "method=mira", "--set", "memory.init=typo.json",
               "--set", "train.total_frames=256", "--run-dir", "typo_run"},
              dir.path());
  CHECK(typo_train.exit_code == typo.exit_code);
  CHECK_THAT(typo_train.err, Catch::Contains(where));
  // With a config, show also checks what training checks next: the env.
  CHECK(
      RunMira({"graph", "show", "prior.json", "--config", "doorkey.yaml"}, dir.path()).exit_code ==
      0);
  WriteText(dir / "lake.yaml", "method: ppo\nenv:\n  name: frozenlake\n");
  const auto lake = RunMira({"graph", "show", "prior.json", "--config", "lake.yaml"}, dir.path());
  CHECK(lake.exit_code == 2);
  CHECK_THAT(lake.err, Catch::Contains("prior.json: a graph for env 'doorkey', the experiment "
                                       "trains on 'frozenlake'"));

  // A folder that is not a MIRA run.
  fs::create_directories(dir / "notarun");
  const auto stats = RunMira({"graph", "stats", "notarun"}, dir.path());
  CHECK(stats.exit_code == 2);
  CHECK_THAT(stats.err, Catch::Contains("notarun: no memory/ folder"));
  fs::create_directories(dir / "empty/memory");
  const auto empty = RunMira({"graph", "stats", "empty"}, dir.path());
  CHECK(empty.exit_code == 1);
  CHECK_THAT(empty.err, Catch::Contains("no graph snapshots"));
  // A missing config for the oracle.
  const auto oracle = RunMira({"graph", "oracle", "nothere.yaml"}, dir.path());
  CHECK(oracle.exit_code == 2);
  CHECK_THAT(oracle.err, Catch::Contains("nothere.yaml"));
  // No subcommand.
  CHECK(RunMira({"graph"}, dir.path()).exit_code == 2);
}
