// mira prior build and LLM-prior training through the real binary: the prior graph file, the
// query report on stderr, the response cache serving a second run, the replay provider, and the
// files and progress.csv columns a MIRA run with offline queries writes.
#include <algorithm>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <set>

#include "mira/core/csv.h"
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

// DoorKey-5x5 MIRA, 2 iterations of 512 frames, its prior from 3 offline queries.
const std::string kPriorConfig =
    mira::test::TinyConfig{.experiment = "tinyprior",
                           .method = "mira",
                           .obs = "symbolic",
                           .eval_episodes = 10,
                           .total_frames = 1024,
                           .extra = "llm:\n  offline_queries: 3\n  cache_dir: cache\n"}
        .Yaml();

// Cache entry files under `dir`.
size_t CacheFiles(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == ".json") ++n;
  }
  return n;
}

}  // namespace

TEST_CASE("prior build writes a graph that graph show reads and reports the queries",
          "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const auto r = RunMira(
      {"prior", "build", "mira.yaml", "-o", "prior.json", "--calls", "calls.jsonl"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.empty());  // the graph went to the file
  CHECK_THAT(r.err,
             Catch::Contains("3 offline queries (3 completions, 0 from the cache), 3 accepted, "
                             "0 screened out, 0 errors"));
  const json g = json::parse(ReadText(dir / "prior.json"));
  CHECK(g["format"] == "mira-graph");
  CHECK(g["env"] == "doorkey");
  REQUIRE_FALSE(g["segments"].empty());
  std::set<uint64_t> levels;
  for (const json& s : g["segments"]) {
    INFO(s.dump());
    CHECK(s["source"] == "offline_llm");
    CHECK(s["r_hat"].get<double>() > 0.0);
    CHECK(s["confidence"].get<double>() >= 0.65);  // screened by token confidence at tau
    levels.insert(s["level"].get<uint64_t>());
  }
  CHECK(levels == std::set<uint64_t>{0, 1, 2});  // the first 3 training levels
  CHECK_THAT(r.err, Catch::Contains(std::to_string(g["segments"].size()) +
                                    " segment(s) after phase splitting"));
  // One cache entry per query, one log line per query.
  CHECK(CacheFiles(dir / "cache") == 3);
  const auto calls = Lines(ReadText(dir / "calls.jsonl"));
  REQUIRE(calls.size() == 3);
  for (const std::string& line : calls) {
    INFO(line);
    const json c = json::parse(line);
    CHECK(c["kind"] == "offline");
    CHECK(c["result"] == "accepted");
  }

  const auto show = RunMira({"graph", "show", "prior.json"}, dir.path());
  INFO(show.err);
  REQUIRE(show.exit_code == 0);
  CHECK_THAT(show.out, Catch::StartsWith("memory graph for doorkey: "));
  CHECK_THAT(show.out, Catch::Contains(std::to_string(g["segments"].size()) + " segment(s)"));
  CHECK_THAT(show.out, Catch::Contains("offline_llm"));

  // Without -o the same graph goes to stdout (from the cache this time).
  const auto to_stdout = RunMira({"prior", "build", "mira.yaml"}, dir.path());
  REQUIRE(to_stdout.exit_code == 0);
  CHECK(to_stdout.out == ReadText(dir / "prior.json"));
}

TEST_CASE("a second prior build is served entirely from the cache", "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const auto first = RunMira({"prior", "build", "mira.yaml", "-o", "a.json"}, dir.path());
  INFO(first.err);
  REQUIRE(first.exit_code == 0);
  CHECK_THAT(first.err, Catch::Contains("(3 completions, 0 from the cache)"));
  const auto second = RunMira({"prior", "build", "mira.yaml", "-o", "b.json"}, dir.path());
  INFO(second.err);
  REQUIRE(second.exit_code == 0);
  CHECK_THAT(second.err, Catch::Contains("(3 completions, 3 from the cache)"));
  CHECK(ReadText(dir / "a.json") == ReadText(dir / "b.json"));
  CHECK(CacheFiles(dir / "cache") == 3);
  // A read-only cache serves the same; another teacher profile is another question.
  const auto ro =
      RunMira({"prior", "build", "mira.yaml", "-o", "c.json", "--set", "llm.cache_mode=read_only"},
              dir.path());
  REQUIRE(ro.exit_code == 0);
  CHECK_THAT(ro.err, Catch::Contains("(3 completions, 3 from the cache)"));
  const auto full = RunMira(
      {"prior", "build", "mira.yaml", "-o", "d.json", "--set", "llm.profile=full"}, dir.path());
  REQUIRE(full.exit_code == 0);
  CHECK_THAT(full.err, Catch::Contains("(3 completions, 0 from the cache)"));
  CHECK(CacheFiles(dir / "cache") == 6);
  // The replay provider answers what the simulated teacher once answered.
  const auto replay = RunMira(
      {"prior", "build", "mira.yaml", "-o", "e.json", "--set", "llm.provider=replay"}, dir.path());
  INFO(replay.err);
  REQUIRE(replay.exit_code == 0);
  CHECK_THAT(replay.err, Catch::Contains("(3 completions, 3 from the cache), 3 accepted"));
  CHECK(ReadText(dir / "e.json") == ReadText(dir / "a.json"));
}

TEST_CASE("the replay provider with an empty cache screens every query out", "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const auto r = RunMira({"prior", "build", "mira.yaml", "-o", "prior.json", "--set",
                          "llm.provider=replay", "--set", "llm.cache_dir=empty"},
                         dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK_THAT(r.err, Catch::Contains("3 offline queries (0 completions, 0 from the cache), "
                                    "0 accepted, 3 screened out, 0 errors"));
  CHECK_THAT(r.err, Catch::Contains("not in the cache"));
  const json g = json::parse(ReadText(dir / "prior.json"));
  CHECK(g["segments"].empty());
  CHECK_FALSE(g["goals"].empty());  // the final goal, from the env's plan
  CHECK(CacheFiles(dir / "empty") == 0);

  // With llm.on_miss: error the first miss stops the command, naming the problem.
  const auto strict =
      RunMira({"prior", "build", "mira.yaml", "-o", "strict.json", "--set", "llm.provider=replay",
               "--set", "llm.cache_dir=empty", "--set", "llm.on_miss=error"},
              dir.path());
  CHECK(strict.exit_code != 0);
  CHECK_THAT(strict.err, Catch::Contains("not in the cache") && Catch::Contains("llm.on_miss"));
  CHECK_FALSE(fs::exists(dir / "strict.json"));
  // Replay without a cache is a config error naming the key.
  const auto no_cache = RunMira({"prior", "build", "mira.yaml", "--set", "llm.provider=replay",
                                 "--set", "llm.cache_mode=off"},
                                dir.path());
  CHECK(no_cache.exit_code == 2);
  CHECK_THAT(no_cache.err, Catch::Contains("llm.cache_mode"));
}

TEST_CASE("prior build refuses configs it cannot ask for", "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const auto none =
      RunMira({"prior", "build", "mira.yaml", "--set", "llm.offline_queries=0"}, dir.path());
  CHECK(none.exit_code == 2);
  CHECK_THAT(none.err, Catch::Contains("llm.offline_queries"));
  const auto profile =
      RunMira({"prior", "build", "mira.yaml", "--set", "llm.profile=psychic"}, dir.path());
  CHECK(profile.exit_code == 2);
  CHECK_THAT(profile.err, Catch::Contains("llm.profile"));
  CHECK(RunMira({"prior", "build", "missing.yaml"}, dir.path()).exit_code == 2);
  CHECK(RunMira({"prior"}, dir.path()).exit_code == 2);
  CHECK(CacheFiles(dir / "cache") == 0);
}

TEST_CASE("the unreliable teacher's answers are screened out when it is unsure", "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const std::vector<std::string> unreliable = {"--set", "llm.profile=unreliable", "--set",
                                               "llm.offline_queries=8"};
  const auto run = [&](const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> args = {"prior", "build", "mira.yaml", "-o", out};
    args.insert(args.end(), unreliable.begin(), unreliable.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return RunMira(args, dir.path());
  };
  // "... N accepted, M screened out ..." (std::regex trips GCC 12's warnings at -O1).
  const auto counts = [](const std::string& err) {
    INFO(err);
    const size_t acc = err.find(" accepted, ");
    REQUIRE(acc != std::string::npos);
    const size_t begin = err.rfind(' ', acc - 1) + 1;
    const int accepted = std::stoi(err.substr(begin, acc - begin));
    const size_t out_at = acc + std::string(" accepted, ").size();
    REQUIRE(err.find(" screened out", out_at) != std::string::npos);
    return std::pair<int, int>{accepted, std::stoi(err.substr(out_at))};
  };
  // Confident errors look sure: all 8 go in, corrupt as they are.
  const auto sure = run("sure.json", {});
  INFO(sure.err);
  REQUIRE(sure.exit_code == 0);
  CHECK(counts(sure.err) == std::pair<int, int>{8, 0});
  CHECK_THAT(sure.err, !Catch::Contains("0 dropped, 0 step(s) cut"));
  // Unsure ones carry low token probabilities and some answers fail tau.
  const auto unsure = run("unsure.json", {"--set", "llm.confident=false"});
  INFO(unsure.err);
  REQUIRE(unsure.exit_code == 0);
  const auto [accepted, screened] = counts(unsure.err);
  CHECK(accepted + screened == 8);
  CHECK(screened >= 1);
  CHECK_THAT(unsure.err, Catch::Contains("below tau"));
  // Screening off lets every one of them in.
  const auto off =
      run("off.json", {"--set", "llm.confident=false", "--set", "llm.screening=false"});
  REQUIRE(off.exit_code == 0);
  CHECK(counts(off.err) == std::pair<int, int>{8, 0});
}

TEST_CASE("MIRA training with offline queries writes its prior, call log and llm columns",
          "[e2e][llm]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  const auto r = RunMira({"train", "mira.yaml", "--run-dir", "run"}, dir.path());
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.empty());
  const fs::path run = dir / "run";
  REQUIRE(fs::is_regular_file(run / "memory/prior.json"));
  const json prior = json::parse(ReadText(run / "memory/prior.json"));
  CHECK(prior["format"] == "mira-graph");
  CHECK_FALSE(prior["segments"].empty());
  for (const json& s : prior["segments"]) CHECK(s["source"] == "offline_llm");
  REQUIRE(fs::is_regular_file(run / "llm/calls.jsonl"));
  const auto calls = Lines(ReadText(run / "llm/calls.jsonl"));
  CHECK(calls.size() == 3);
  for (const std::string& line : calls) CHECK(json::parse(line)["kind"] == "offline");
  CHECK(CacheFiles(dir / "cache") == 3);

  const Csv csv = ReadCsv(run / "progress.csv");
  REQUIRE(csv.rows.size() == 2);
  for (const char* column : {"llm/queries_offline", "llm/completions", "llm/cache_hits",
                             "llm/screened_out", "llm/errors"}) {
    INFO(column);
    REQUIRE(csv.Column(column).size() == 2);
  }
  for (const std::string& v : csv.Column("llm/queries_offline")) CHECK(v == "3");
  for (const std::string& v : csv.Column("llm/completions")) CHECK(v == "3");
  for (const std::string& v : csv.Column("llm/cache_hits")) CHECK(v == "0");
  for (const std::string& v : csv.Column("llm/screened_out")) CHECK(v == "0");
  for (const std::string& v : csv.Column("llm/errors")) CHECK(v == "0");

  // The prior matches what prior build makes of the same config (from the cache now).
  const auto built = RunMira({"prior", "build", "mira.yaml", "-o", "built.json"}, dir.path());
  REQUIRE(built.exit_code == 0);
  CHECK_THAT(built.err, Catch::Contains("3 from the cache"));
  CHECK(json::parse(ReadText(dir / "built.json"))["segments"] == prior["segments"]);

  // A second run asks the cache, not the teacher.
  const auto again = RunMira({"train", "mira.yaml", "--run-dir", "run2"}, dir.path());
  REQUIRE(again.exit_code == 0);
  for (const std::string& v : ReadCsv(dir / "run2/progress.csv").Column("llm/cache_hits")) {
    CHECK(v == "3");
  }
  CHECK(ReadText(dir / "run2/memory/prior.json") == ReadText(run / "memory/prior.json"));
}

TEST_CASE("mira cache export and import move every entry, checked, and verify and gc mend",
          "[e2e][llm][cache]") {
  TempDir dir;
  WriteText(dir / "mira.yaml", kPriorConfig);
  REQUIRE(RunMira({"prior", "build", "mira.yaml", "-o", "prior.json"}, dir.path()).exit_code == 0);
  REQUIRE(CacheFiles(dir / "cache") == 3);
  const auto exported = RunMira({"cache", "export", "cache", "all.jsonl"}, dir.path());
  INFO(exported.err);
  REQUIRE(exported.exit_code == 0);
  CHECK(Lines(ReadText(dir / "all.jsonl")).size() == 3);
  // Into an empty folder: all three; again: none new.
  const auto first = RunMira({"cache", "import", "all.jsonl", "copy"}, dir.path());
  REQUIRE(first.exit_code == 0);
  CHECK_THAT(first.out, Catch::Contains("3 entries added"));
  CHECK_THAT(RunMira({"cache", "import", "all.jsonl", "copy"}, dir.path()).out,
             Catch::Contains("0 entries added to copy, 3 already there"));
  CHECK(CacheFiles(dir / "copy") == 3);
  // The copy answers the same questions: a replay from it needs no provider.
  const auto replay = RunMira({"prior", "build", "mira.yaml", "-o", "replayed.json", "--set",
                               "llm.provider=replay", "--set", "llm.cache_dir=copy"},
                              dir.path());
  INFO(replay.err);
  REQUIRE(replay.exit_code == 0);
  CHECK(ReadText(dir / "replayed.json") == ReadText(dir / "prior.json"));
  // A line whose key does not match its request is refused (exit 1), the others go in.
  std::vector<std::string> lines = Lines(ReadText(dir / "all.jsonl"));
  json tampered = json::parse(lines[0]);
  tampered["request"]["model"] = "another";
  WriteText(dir / "bad.jsonl", tampered.dump() + "\n" + lines[1] + "\n");
  const auto refused = RunMira({"cache", "import", "bad.jsonl", "fresh"}, dir.path());
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.out, Catch::Contains("1 entries added"));
  CHECK_THAT(refused.err, Catch::Contains("bad.jsonl:1"));
  // verify finds a truncated entry (exit 1); gc removes it; verify is clean again.
  fs::path victim;
  for (const auto& e : fs::recursive_directory_iterator(dir / "copy")) {
    if (e.is_regular_file()) victim = e.path();
  }
  const std::string whole = ReadText(victim);
  WriteText(victim, whole.substr(0, whole.size() / 2));
  CHECK(RunMira({"cache", "verify", "copy"}, dir.path()).exit_code == 1);
  CHECK_THAT(RunMira({"cache", "gc", "copy"}, dir.path()).out, Catch::Contains("removed 1"));
  const auto clean = RunMira({"cache", "verify", "copy"}, dir.path());
  CHECK(clean.exit_code == 0);
  CHECK_THAT(clean.out, Catch::Contains("2 good, 0 corrupt"));
  CHECK_THAT(RunMira({"cache", "stats", "copy"}, dir.path()).out, Catch::Contains("2 entries"));
}
