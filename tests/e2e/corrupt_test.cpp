// Corrupt inputs on resume and at start: a checkpoint of another format version, truncated or
// with a flipped byte; a graph file of another level or grid size; a progress.csv cut shorter
// than its checkpoint. Each is refused with a message naming the file and the reason, and the
// run folder is left as it was.

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "mira/core/blob.h"
#include "support/process.h"
#include "support/tiny_config.h"

namespace fs = std::filesystem;
using mira::test::ReadText;
using mira::test::RunMira;
using mira::test::TempDir;
using mira::test::WriteText;
using nlohmann::json;

namespace {

// PPO on DoorKey-5x5: 16 iterations, a checkpoint every 2.
const mira::test::TinyConfig kTiny{.experiment = "corrupt", .seed = 5, .total_frames = 8192};
const std::string kConfig = kTiny.Yaml();

// Every file of a run folder, relative path -> content.
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().filename() != "meta.json") {
      out[fs::relative(e.path(), dir).string()] = ReadText(e.path());
    }
  }
  return out;
}

// An unfinished run (killed in iteration 7, after the checkpoint of iteration 6) whose
// checkpoint or logs `damage` then changes; resuming it must fail, naming `expected`.
void ResumeRefused(const std::function<void(const fs::path&)>& damage,
                   const std::vector<std::string>& expected) {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kConfig);
  REQUIRE(
      RunMira({"train", "ppo.yaml", "--run-dir", "run"}, dir.path(), {"MIRA_CRASH_AT=rollout:400"})
          .exit_code == 128 + 9);
  damage(dir / "run");
  const auto before = Files(dir / "run");
  const auto r = RunMira({"train", "ppo.yaml", "--run-dir", "run", "--resume"}, dir.path());
  INFO(r.err);
  CHECK((r.exit_code == 1 || r.exit_code == 2));
  for (const std::string& part : expected) CHECK_THAT(r.err, Catch::Contains(part));
  CHECK(Files(dir / "run") == before);
  CHECK(json::parse(ReadText(dir / "run/meta.json"))["status"] == "failed");
}

}  // namespace

TEST_CASE("a checkpoint of another format version is refused on resume", "[e2e][corrupt]") {
  ResumeRefused(
      [](const fs::path& run) {
        mira::core::BlobWriter w("miraCKP1", 2);  // a newer build's checkpoint
        w.String("whatever a later version keeps");
        WriteText(run / "checkpoints/last.ckpt", w.Finish());
      },
      {"checkpoint run/checkpoints/last.ckpt", "format version 2 is not one this build reads"});
}

TEST_CASE("a truncated or bit-flipped checkpoint is refused on resume", "[e2e][corrupt]") {
  const bool truncate = GENERATE(true, false);
  ResumeRefused(
      [truncate](const fs::path& run) {
        std::string blob = ReadText(run / "checkpoints/last.ckpt");
        if (truncate) {
          blob.resize(blob.size() / 2);
        } else {
          blob[blob.size() / 3] = static_cast<char>(blob[blob.size() / 3] ^ 0x10);
        }
        WriteText(run / "checkpoints/last.ckpt", blob);
      },
      {"checkpoint run/checkpoints/last.ckpt", "checksum mismatch"});
}

TEST_CASE("a progress.csv shorter than its checkpoint is refused on resume", "[e2e][corrupt]") {
  ResumeRefused(
      [](const fs::path& run) {
        // Keep the header and 3 rows: the checkpoint holds 6 iterations.
        const std::string text = ReadText(run / "progress.csv");
        size_t cut = 0;
        for (int line = 0; line < 4; ++line) cut = text.find('\n', cut) + 1;
        WriteText(run / "progress.csv", text.substr(0, cut));
      },
      {"run/progress.csv", "has 3 complete rows but the checkpoint expects 6"});
}

TEST_CASE("a progress.csv with other columns is refused on resume", "[e2e][corrupt]") {
  ResumeRefused(
      [](const fs::path& run) {
        std::string text = ReadText(run / "progress.csv");
        text.replace(0, text.find(','), "time/other");
        WriteText(run / "progress.csv", text);
      },
      {"run/progress.csv", "header differs"});
}

TEST_CASE("a graph file of another grid size or level is refused, naming file and segment",
          "[e2e][corrupt]") {
  TempDir dir;
  const std::string size = GENERATE(std::string("8"), std::string("5"));
  // The oracle's graph for DoorKey of `size`, given to a DoorKey-5x5 run; for size 5 every
  // segment is moved to the next training level, whose layout differs.
  WriteText(dir / "oracle.yaml", "method: ppo\nenv:\n  name: doorkey\n  size: " + size +
                                     "\n  train_levels: {count: 8, start: 0}\n");
  REQUIRE(RunMira({"graph", "oracle", "oracle.yaml", "-o", "graph.json"}, dir.path()).exit_code ==
          0);
  if (size == "5") {
    json g = json::parse(ReadText(dir / "graph.json"));
    for (json& s : g["segments"]) s["level"] = (s["level"].get<int>() + 1) % 8;
    WriteText(dir / "graph.json", g.dump());
  }
  mira::test::TinyConfig mira = kTiny;
  mira.method = "mira";
  mira.extra = "memory:\n  init: graph.json\n";
  WriteText(dir / "mira.yaml", mira.Yaml());
  const auto r = RunMira({"train", "mira.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("graph.json: segment ") &&
                        Catch::Contains("(a graph of another level or grid size?)"));
  CHECK_FALSE(fs::exists(dir / "run/summary.json"));
  CHECK_FALSE(fs::exists(dir / "run/checkpoints/last.ckpt"));
}

TEST_CASE("a damaged last checkpoint on resume names the intact best one, whose advice works",
          "[e2e][corrupt]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kConfig);
  REQUIRE(
      RunMira({"train", "ppo.yaml", "--run-dir", "run"}, dir.path(), {"MIRA_CRASH_AT=rollout:400"})
          .exit_code == 128 + 9);
  REQUIRE(fs::exists(dir / "run/checkpoints/best.ckpt"));
  std::string blob = ReadText(dir / "run/checkpoints/last.ckpt");
  blob.resize(blob.size() / 2);
  WriteText(dir / "run/checkpoints/last.ckpt", blob);
  const auto r = RunMira({"train", "ppo.yaml", "--run-dir", "run", "--resume"}, dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("checkpoint run/checkpoints/last.ckpt: checksum mismatch") &&
                        Catch::Contains("; run/checkpoints/best.ckpt is intact (iteration ") &&
                        Catch::Contains("copy it over run/checkpoints/last.ckpt and run --resume "
                                        "again"));
  // Following it, the run goes on from the best checkpoint's iteration and writes the rows an
  // uninterrupted run writes.
  fs::copy_file(dir / "run/checkpoints/best.ckpt", dir / "run/checkpoints/last.ckpt",
                fs::copy_options::overwrite_existing);
  const auto again = RunMira({"train", "ppo.yaml", "--run-dir", "run", "--resume"}, dir.path());
  INFO(again.err);
  REQUIRE(again.exit_code == 0);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "whole"}, dir.path()).exit_code == 0);
  CHECK(mira::test::ProgressWithoutTimes(dir / "run/progress.csv") ==
        mira::test::ProgressWithoutTimes(dir / "whole/progress.csv"));
}

TEST_CASE("mira eval of a damaged checkpoint suggests the run's other one when it is intact",
          "[e2e][corrupt]") {
  TempDir dir;
  WriteText(dir / "ppo.yaml", kConfig);
  REQUIRE(RunMira({"train", "ppo.yaml", "--run-dir", "run"}, dir.path()).exit_code == 0);
  const fs::path last = dir / "run/checkpoints/last.ckpt", best = dir / "run/checkpoints/best.ckpt";
  REQUIRE(fs::exists(best));
  const auto flip = [](const fs::path& file) {
    std::string blob = ReadText(file);
    blob[blob.size() / 3] = static_cast<char>(blob[blob.size() / 3] ^ 0x10);
    WriteText(file, blob);
  };
  const std::string intact_last = ReadText(last);
  flip(last);
  const auto r = RunMira({"eval", "run", "--episodes", "2"}, dir.path());
  INFO(r.err);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.err, Catch::Contains("checkpoint run/checkpoints/last.ckpt: checksum mismatch") &&
                        Catch::Contains("; run/checkpoints/best.ckpt is intact (iteration ") &&
                        Catch::Contains("evaluate it with --checkpoint best"));
  CHECK(RunMira({"eval", "run", "--episodes", "2", "--checkpoint", "best"}, dir.path()).exit_code ==
        0);
  // The other way round; and with both damaged there is nothing to suggest.
  WriteText(last, intact_last);
  flip(best);
  const auto b = RunMira({"eval", "run", "--episodes", "2", "--checkpoint", "best"}, dir.path());
  CHECK(b.exit_code == 1);
  CHECK_THAT(b.err, Catch::Contains("; run/checkpoints/last.ckpt is intact (iteration 16, 8192 "
                                    "frames): evaluate it with --checkpoint last"));
  flip(last);
  const auto both = RunMira({"eval", "run", "--episodes", "2"}, dir.path());
  CHECK(both.exit_code == 1);
  CHECK_THAT(both.err, Catch::Contains("checksum mismatch") && !Catch::Contains("is intact"));
}
