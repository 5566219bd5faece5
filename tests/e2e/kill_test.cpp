// Runs killed with SIGKILL at chosen moments (core/crash_point.h: mid-rollout, mid-update, half-way
// through a checkpoint, snapshot, call-log or cache write) and at random moments, then resumed:
// each finishes with the rows, episodes and graph snapshots of an uninterrupted run, and no file
// in the run folder or the cache is half-written under its final name.

#include <catch2/catch.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "support/process.h"
#include "support/tiny_config.h"

namespace fs = std::filesystem;
using mira::test::Csv;
using mira::test::Lines;
using mira::test::ReadCsv;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// MIRA on DoorKey-5x5 (symbolic, 24 iterations of 512 frames) with an empty graph, so online
// questions (answered by the simulated teacher and cached) come often; the graph grows from
// them and from the agent's own segments, and is snapshot every 2 iterations.
const std::string kConfig =
    mira::test::TinyConfig{
        .experiment = "killed",
        .method = "mira",
        .seed = 3,
        .obs = "symbolic",
        .total_frames = 12288,
        .checkpoint_every = 3,
        .extra =
            "memory:\n  snapshot_every: 2\n  agent_segments: completed\n  agent_min_r_hat: 0.0\n"
            "llm:\n  online_trigger: 2\n  online_cooldown: 2\n  online_budget: 12\n"
            "shaping:\n  xi: {end_at: 1.0}\n"}
        .Yaml();

std::vector<std::string> Train(const std::string& run, const std::string& cache) {
  return {"train", "mira.yaml", "--run-dir", run, "--set", "llm.cache_dir=" + cache};
}

// Files in `dir` (recursively), relative path -> content.
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = ReadText(e.path());
  }
  return out;
}

bool IsTemporary(const std::string& name) { return name.find(".tmp.") != std::string::npos; }

// What a killed run left: every file under its final name is whole (JSON parses, CSV lines are
// complete but for a torn last row, which the resume drops). Returns the temporaries left.
int CheckNothingHalfWritten(const fs::path& run) {
  int temporaries = 0;
  for (const auto& [name, text] : Files(run)) {
    INFO(run.filename().string() << "/" << name);
    if (IsTemporary(fs::path(name).filename().string())) {
      ++temporaries;
      continue;
    }
    if (fs::path(name).extension() == ".json") {
      CHECK(json::accept(text));
    } else if (fs::path(name).extension() == ".jsonl") {
      for (const std::string& line : Lines(text)) CHECK(json::accept(line));
    }
  }
  return temporaries;
}

// The progress rows without the columns a resume may change: wall time, and the cache's share
// (questions asked between the last checkpoint and the kill are cache hits the second time).
std::vector<std::vector<std::string>> ComparableRows(const fs::path& file) {
  const Csv csv = ReadCsv(file);
  std::vector<size_t> keep;
  for (size_t c = 0; c < csv.header.size(); ++c) {
    const std::string& n = csv.header[c];
    if (n != "time/time_elapsed" && n != "time/fps" && n != "llm/cache_hits" &&
        n != "llm/tokens_in" && n != "llm/tokens_out") {
      keep.push_back(c);
    }
  }
  std::vector<std::vector<std::string>> out;
  for (const auto& row : csv.rows) {
    std::vector<std::string> cells;
    for (size_t c : keep) cells.push_back(row.at(c));
    out.push_back(cells);
  }
  return out;
}

std::map<std::string, std::string> Snapshots(const fs::path& run) {
  std::map<std::string, std::string> out;
  for (const auto& [name, text] : Files(run / "memory")) {
    if (name.rfind("graph_", 0) == 0) out[name] = text;
  }
  return out;
}

// The uninterrupted run every killed one is compared with, trained once for all the tests here
// (in a folder of its own, with its own cache).
const fs::path& Whole() {
  static const TempDir dir;
  static const fs::path whole = [] {
    WriteText(dir / "mira.yaml", kConfig);
    const auto r = RunMira(Train("whole", "cache_whole"), dir.path());
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    return dir / "whole";
  }();
  return whole;
}

// Resumes `run` and checks it against the uninterrupted run.
void ResumeAndCompare(const TempDir& dir, const std::string& run, const std::string& cache) {
  const fs::path& whole = Whole();
  std::vector<std::string> resume = Train(run, cache);
  resume.push_back("--resume");
  const auto resumed = RunMira(resume, dir.path());
  INFO(resumed.err);
  REQUIRE(resumed.exit_code == 0);
  CHECK(ComparableRows(dir / run / "progress.csv") == ComparableRows(whole / "progress.csv"));
  CHECK(ReadText(dir / run / "episodes.csv") == ReadText(whole / "episodes.csv"));
  CHECK(Snapshots(dir / run) == Snapshots(whole));
  CHECK(json::parse(ReadText(dir / run / "meta.json"))["status"] == "done");
  // The resume removed the killed run's temporaries; nothing half-written is left anywhere.
  for (const auto& [name, text] : Files(dir / run)) {
    INFO(name);
    CHECK_FALSE(IsTemporary(fs::path(name).filename().string()));
  }
  CHECK(RunMira({"cache", "verify", cache}, dir.path()).exit_code == 0);
}

}  // namespace

TEST_CASE("a run killed at a chosen moment resumes to the uninterrupted run's results",
          "[e2e][kill]") {
  const auto online = ReadCsv(Whole() / "progress.csv").Numbers("llm/queries_online");
  REQUIRE(online.back() >= 4);  // the cache is written during training, not only at its start

  // point, and whether the kill leaves a temporary file behind (a write cut in half).
  // Rollouts take 64 steps and updates 8 minibatches per iteration; checkpoints every 3.
  const auto [point, mid_write] = GENERATE(table<std::string, bool>({
      {"rollout:500", false},       // iteration 8, after the checkpoint of iteration 6
      {"update:37", false},         // iteration 5
      {"write@last.ckpt:3", true},  // half-way through the third checkpoint
      {"write@best.ckpt:2", true},
      {"write@graph_:5", true},  // a graph snapshot
      {"write@meta.json:2", true},
      {"write@.tmp.:3", true},  // a cache entry (written as .tmp.<tag>, then linked)
  }));
  INFO("MIRA_CRASH_AT=" << point);
  TempDir dir;
  WriteText(dir / "mira.yaml", kConfig);
  const std::string cache = "cache_killed";
  const auto killed = RunMira(Train("killed", cache), dir.path(), {"MIRA_CRASH_AT=" + point});
  REQUIRE(killed.exit_code == 128 + 9);
  REQUIRE_FALSE(fs::exists(dir / "killed/summary.json"));
  const int left = CheckNothingHalfWritten(dir / "killed") + CheckNothingHalfWritten(dir / cache);
  CHECK(left == (mid_write ? 1 : 0));
  ResumeAndCompare(dir, "killed", cache);
}

TEST_CASE("a run killed at random moments, again and again, resumes to the same results",
          "[e2e][kill]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kConfig);
  // Kills at pseudo-random points of the run's rollout steps (fixed seed, so the test is
  // repeatable); each resume continues from whatever the previous kill left.
  std::mt19937 rng(20261213);
  const auto random_point = [&](int round) {
    // The run passes 1536 rollout steps, 192 minibatch updates and ~70 atomic writes: each
    // point comes within the first quarter of what is left, so most rounds kill.
    static const std::pair<const char*, int> kinds[] = {
        {"rollout", 400}, {"update", 50}, {"write@", 20}};
    const auto& [kind, most] = kinds[round % 3];
    return std::string(kind) + ":" +
           std::to_string(std::uniform_int_distribution<int>(1, most)(rng));
  };
  std::vector<std::string> args = Train("killed", "cache_killed");
  int kills = 0;
  for (int round = 0; round < 5; ++round) {
    const std::string at = random_point(round);
    const auto r = RunMira(args, dir.path(), {"MIRA_CRASH_AT=" + at});
    INFO("round " << round << " MIRA_CRASH_AT=" << at << "\n" << r.err);
    REQUIRE((r.exit_code == 128 + 9 || r.exit_code == 0));
    CheckNothingHalfWritten(dir / "killed");
    if (r.exit_code == 0) break;  // the run ended before the point came
    ++kills;
    if (args.back() != "--resume") args.push_back("--resume");
  }
  CHECK(kills >= 3);
  ResumeAndCompare(dir, "killed", "cache_killed");
}

TEST_CASE("a malformed MIRA_CRASH_AT is reported, not silently ignored", "[e2e][kill]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kConfig);
  const auto r =
      RunMira({"train", "mira.yaml", "--run-dir", "run", "--set", "train.total_frames=512"},
              dir.path(), {"MIRA_CRASH_AT=rollout"});
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("MIRA_CRASH_AT='rollout' is not <point>"));
}

TEST_CASE("cache gc keeps a young temporary file and removes an old one", "[e2e][kill]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kConfig);
  REQUIRE(RunMira({"train", "mira.yaml", "--run-dir", "run", "--set", "llm.cache_dir=cache"},
                  dir.path(), {"MIRA_CRASH_AT=write@.tmp.:1"})
              .exit_code == 128 + 9);
  fs::path left;
  for (const auto& e : fs::recursive_directory_iterator(dir / "cache")) {
    if (e.is_regular_file() && IsTemporary(e.path().filename().string())) left = e.path();
  }
  REQUIRE_FALSE(left.empty());
  // Young: perhaps a writer at work in another run of the sweep.
  CHECK_THAT(RunMira({"cache", "gc", "cache"}, dir.path()).out, Catch::Contains("0 temporary"));
  REQUIRE(fs::exists(left));
  fs::last_write_time(left, fs::file_time_type::clock::now() - std::chrono::minutes(5));
  CHECK_THAT(RunMira({"cache", "gc", "cache"}, dir.path()).out, Catch::Contains("1 temporary"));
  CHECK_FALSE(fs::exists(left));
}
