// Every recorded reference episode replays through our simulators with zero mismatches.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "mira/core/error.h"
#include "mira/env/golden.h"

namespace mira::env {
namespace {

const std::string kGoldenDir = std::string(MIRA_GOLDEN_DIR);

struct GoldenFile {
  const char* name;
  const char* kind;
  int records;  // episodes (tables, tiles, manifest entries)
  int steps;    // MANIFEST.json's step counts
  bool has_rgb;
};

// The developer golden set as MANIFEST.json describes it; a missing file fails.
constexpr GoldenFile kFiles[] = {
    {"MiniGrid-DoorKey-5x5-v0.jsonl", "minigrid", 20, 913, true},
    {"MiniGrid-DoorKey-8x8-v0.jsonl", "minigrid", 20, 1645, true},
    {"MiniGrid-LavaCrossingS9N1-v0.jsonl", "minigrid", 20, 1745, true},
    {"MiniGrid-RedBlueDoors-6x6-v0.jsonl", "minigrid", 20, 1260, true},
    {"BabyAI-GoToRedBall-v0.jsonl", "minigrid", 20, 664, true},
    {"BabyAI-GoToRedBallNoDists-v0.jsonl", "minigrid", 20, 496, true},
    {"DoorKey-8x8-inserted-distractors.jsonl", "minigrid", 6, 764, true},
    {"FrozenLake-v1-8x8.jsonl", "frozenlake", 18, 722, false},
    {"FrozenLake-v1-8x8-slippery.jsonl", "frozenlake", 6, 223, false},
    {"FrozenLake-v1-8x8-P.json", "frozenlake-table", 2, 0, false},
    {"tiles-8px.json", "tiles", 510, 0, false},
    {"MANIFEST.json", "manifest", 11, 0, false},
};

std::string Describe(const ReplayReport& report) {
  std::string text;
  for (const Mismatch& m : report.first_mismatches) {
    text += m.episode_id + " step " + std::to_string(m.step) + " " + m.field + ": expected " +
            m.expected.substr(0, 200) + ", got " + m.got.substr(0, 200) + "\n";
  }
  return text;
}

TEST_CASE("every golden file replays with zero mismatches", "[conformance][golden]") {
  int total_steps = 0;
  int total_frames = 0;
  for (const GoldenFile& f : kFiles) {
    const std::string path = kGoldenDir + "/" + f.name;
    INFO(path);
    REQUIRE(std::filesystem::exists(path));  // never skip: a missing golden file is a failure
    const ReplayReport report = ReplayGoldenFile(path);
    INFO(Describe(report));
    CHECK(report.kind == f.kind);
    CHECK(report.failed == 0);
    CHECK(report.passed == f.records);
    CHECK(report.steps == f.steps);
    CHECK(report.first_mismatches.empty());
    if (f.has_rgb) CHECK(report.rgb_frames > 0);
    total_steps += report.steps;
    total_frames += report.rgb_frames;
  }
  CHECK(total_steps == 913 + 1645 + 1745 + 1260 + 664 + 496 + 764 + 722 + 223);
  CHECK(total_frames >= 150);
}

// A scratch folder for files the error tests write.
std::filesystem::path ScratchDir() {
  const auto dir = std::filesystem::temp_directory_path() / "mira_golden_test";
  std::filesystem::create_directories(dir);
  return dir;
}

TEST_CASE("a missing golden file is a runtime error naming it", "[conformance][golden]") {
  const std::string path = (ScratchDir() / "does-not-exist.jsonl").string();
  REQUIRE_THROWS_AS(ReplayGoldenFile(path), core::RuntimeError);
  REQUIRE_THROWS_WITH(ReplayGoldenFile(path), Catch::Contains("does-not-exist.jsonl"));
}

TEST_CASE("a malformed golden line is a runtime error naming file and line",
          "[conformance][golden]") {
  // Line 1 is a real record, line 2 broken JSON, so the error must point at line 2.
  std::ifstream in(kGoldenDir + "/MiniGrid-DoorKey-5x5-v0.jsonl");
  std::string first;
  REQUIRE(std::getline(in, first));
  const auto path = ScratchDir() / "broken.jsonl";
  {
    std::ofstream out(path);
    out << first << "\n{\"format\": \"minigrid-golden-v1\", \"episode_id\": \n";
  }
  REQUIRE_THROWS_AS(ReplayGoldenFile(path.string()), core::RuntimeError);
  REQUIRE_THROWS_WITH(ReplayGoldenFile(path.string()), Catch::Contains("broken.jsonl:2"));

  // Valid JSON without the documented fields is malformed too.
  {
    std::ofstream out(path);
    out << "{\"format\": \"minigrid-golden-v1\", \"episode_id\": \"x\", \"env_id\": "
           "\"MiniGrid-DoorKey-5x5-v0\"}\n";
  }
  REQUIRE_THROWS_WITH(ReplayGoldenFile(path.string()),
                      Catch::Contains("broken.jsonl:1") && Catch::Contains("make_kwargs"));
}

TEST_CASE("a golden record the simulators refuse is a runtime error naming file and line",
          "[conformance][golden]") {
  // Each of these once escaped as another exception (env::ParamError, found by fuzzing; an
  // internal error for an action out of range) or was undefined behaviour (1e300 read as int).
  std::ifstream in(kGoldenDir + "/FrozenLake-v1-8x8.jsonl");
  std::string line;
  REQUIRE(std::getline(in, line));
  const nlohmann::json record = nlohmann::json::parse(line);
  REQUIRE(record.at("steps").size() > 0);
  const auto path = ScratchDir() / "refused.jsonl";
  const auto expect_refused = [&](const std::string& what, const nlohmann::json& bad) {
    INFO(what);
    {
      std::ofstream out(path);
      out << record.dump() << "\n" << bad.dump() << "\n";
    }
    REQUIRE_THROWS_AS(ReplayGoldenFile(path.string()), core::RuntimeError);
    REQUIRE_THROWS_WITH(ReplayGoldenFile(path.string()), Catch::Contains("refused.jsonl:2"));
  };
  nlohmann::json bad = record;
  bad["nrow"] = 7;
  expect_refused("a map size FrozenLake does not have", bad);
  bad = record;
  bad["steps"][0]["action"] = 9;
  expect_refused("an action out of range", bad);
  bad = record;
  bad["steps"][0]["t"] = 1e300;
  expect_refused("a step number no int holds", bad);

  // A manifest names files beside it, never a path elsewhere.
  const auto manifest = ScratchDir() / "MANIFEST.json";
  {
    std::ofstream out(manifest);
    out << R"({"format": "minigrid-golden-v1",)"
        << R"( "files": {"/dev/zero": {"bytes": 1, "sha256": ""}}})";
  }
  REQUIRE_THROWS_WITH(ReplayGoldenFile(manifest.string()), Catch::Contains("/dev/zero"));
}

TEST_CASE("a tampered golden episode is reported as a mismatch, not a pass",
          "[conformance][golden]") {
  std::ifstream in(kGoldenDir + "/MiniGrid-DoorKey-8x8-v0.jsonl");
  std::string first;
  REQUIRE(std::getline(in, first));
  // Flip the first step's reward field to a wrong value.
  const auto at = first.find("\"reward\":");
  REQUIRE(at != std::string::npos);
  const auto end = first.find(',', at);
  first.replace(at, end - at, "\"reward\":0.5");
  const auto path = ScratchDir() / "tampered.jsonl";
  {
    std::ofstream out(path);
    out << first << "\n";
  }
  const ReplayReport report = ReplayGoldenFile(path.string());
  CHECK(report.failed == 1);
  CHECK(report.passed == 0);
  REQUIRE(!report.first_mismatches.empty());
  CHECK(report.first_mismatches[0].field == "reward");
  CHECK(report.first_mismatches[0].step == 1);
  CHECK(report.first_mismatches[0].expected == "0.5");
}

}  // namespace
}  // namespace mira::env
