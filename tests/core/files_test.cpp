// Atomic writes, append-only CSV logs and run folders.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "mira/core/csv.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/run_dir.h"
#include "support/process.h"

namespace fs = std::filesystem;
using mira::core::CsvWriter;
using mira::core::RunDir;
using mira::core::RunOpenMode;
using mira::core::RunState;
using mira::test::ReadText;
using mira::test::TempDir;
using mira::test::WriteText;

TEST_CASE("an atomic write replaces the whole file and leaves no temporary behind", "[files]") {
  TempDir dir;
  WriteText(dir / "f.txt", "old");
  mira::core::WriteFileAtomic(dir / "f.txt", "new content");
  CHECK(ReadText(dir / "f.txt") == "new content");
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += e.is_regular_file();
  CHECK(entries == 1);
}

TEST_CASE("a writer killed mid-write leaves the old file intact", "[files]") {
  TempDir dir;
  const fs::path target = dir / "state.json";
  WriteText(target, "{\"old\": true}\n");
  // A big payload keeps the child inside its write loop long enough to be killed there.
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    const std::string payload(512u << 20, 'x');
    mira::core::WriteFileAtomic(target, payload);
    _exit(0);
  }
  // Wait until the temporary file has started to grow, then kill the writer.
  bool started = false;
  for (int i = 0; i < 20000 && !started; ++i) {
    for (const auto& e : fs::directory_iterator(dir.path())) {
      std::error_code ec;
      if (e.path().filename().string().rfind("state.json.tmp.", 0) == 0 &&
          fs::file_size(e.path(), ec) > 0) {
        started = true;
      }
    }
    if (!started) std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  REQUIRE(started);
  REQUIRE(WIFSIGNALED(status));
  CHECK(ReadText(target) == "{\"old\": true}\n");
}

TEST_CASE("a failed atomic write names the file and the reason", "[files]") {
  TempDir dir;
  CHECK_THROWS_WITH(mira::core::WriteFileAtomic(dir / "missing/f.txt", "x"),
                    Catch::StartsWith("cannot write " + (dir / "missing/f.txt").string()) &&
                        Catch::Contains("No such file or directory"));
}

TEST_CASE("a CSV log writes its header once and one row per call", "[files][csv]") {
  TempDir dir;
  {
    auto w = CsvWriter::Create(dir / "p.csv", {"a", "b"});
    w.WriteRow(std::vector<std::string>{"1", "x,y"});
    w.WriteRow(std::vector<std::string>{"2", "say \"hi\""});
    CHECK(w.Rows() == 2);
  }
  CHECK(ReadText(dir / "p.csv") == "a,b\n1,\"x,y\"\n2,\"say \"\"hi\"\"\"\n");
  CHECK(mira::core::ParseCsvLine("2,\"say \"\"hi\"\"\"") ==
        std::vector<std::string>{"2", "say \"hi\""});
}

TEST_CASE("resuming a CSV log drops a torn last line and keeps the complete rows", "[files][csv]") {
  TempDir dir;
  WriteText(dir / "p.csv", "a,b\n1,2\n3,4\n5,");
  {
    auto w = CsvWriter::Resume(dir / "p.csv", {"a", "b"}, std::nullopt);
    CHECK(w.Rows() == 2);
    w.WriteRow(std::vector<std::string>{"5", "6"});
  }
  CHECK(ReadText(dir / "p.csv") == "a,b\n1,2\n3,4\n5,6\n");
  // Keeping fewer rows truncates to the checkpoint's count.
  {
    auto w = CsvWriter::Resume(dir / "p.csv", {"a", "b"}, 1);
    CHECK(w.Rows() == 1);
  }
  CHECK(ReadText(dir / "p.csv") == "a,b\n1,2\n");
}

TEST_CASE("resuming a CSV log with other columns or too few rows is refused", "[files][csv]") {
  TempDir dir;
  WriteText(dir / "p.csv", "a,b\n1,2\n");
  CHECK_THROWS_WITH(CsvWriter::Resume(dir / "p.csv", {"a", "c"}, std::nullopt),
                    Catch::StartsWith((dir / "p.csv").string() + ": header differs"));
  CHECK_THROWS_WITH(CsvWriter::Resume(dir / "p.csv", {"a", "b"}, 5),
                    Catch::Contains("has 1 complete rows but the checkpoint expects 5"));
}

TEST_CASE("CSV number cells read back exactly and leave not-applicable empty", "[files][csv]") {
  CHECK(mira::core::CsvCell(0.1) == "0.1");
  CHECK(std::stod(mira::core::CsvCell(1.0 / 3.0)) == 1.0 / 3.0);
  CHECK(mira::core::CsvCell(std::nan("")) == "");
  CHECK(mira::core::CsvCell(int64_t{-12}) == "-12");
}

TEST_CASE("run folder: a new folder is created and locked", "[files][rundir]") {
  TempDir dir;
  const fs::path run = dir / "runs/exp/var/seed0";
  CHECK(mira::core::InspectRunDir(run) == RunState::kAbsent);
  RunDir open = RunDir::Open(run, RunOpenMode::kNew);
  CHECK(fs::is_directory(run));
  CHECK_FALSE(open.Resuming());
  // A second opener is refused while the first holds it.
  CHECK_THROWS_WITH(RunDir::Open(run, RunOpenMode::kResume),
                    Catch::Contains("in use by another mira process"));
}

TEST_CASE("run folder: a folder in use is said to be in use first, whatever it holds",
          "[files][rundir]") {
  TempDir dir;
  const fs::path run = dir / "r";
  RunDir first = RunDir::Open(run, RunOpenMode::kNew);
  // The first process has written its meta.json: to anyone else the run looks unfinished, but
  // the folder is busy, and that is what a second `train` (without --resume) hears, with the
  // same exception type as a second `train --resume` or `--overwrite`.
  WriteText(run / "meta.json", "{\"format\": \"mira-meta-v1\"}");
  for (RunOpenMode mode : {RunOpenMode::kNew, RunOpenMode::kResume, RunOpenMode::kOverwrite}) {
    CHECK_THROWS_AS(RunDir::Open(run, mode), mira::core::RuntimeError);
    CHECK_THROWS_WITH(RunDir::Open(run, mode), Catch::Contains("in use by another mira process"));
  }
  CHECK(fs::exists(run / "meta.json"));  // nothing of the first run was touched
  // Once it is released, the usual advice comes back.
  { RunDir released = std::move(first); }
  CHECK_THROWS_WITH(RunDir::Open(run, RunOpenMode::kNew),
                    Catch::Contains("unfinished run; pass --resume"));
}

TEST_CASE("run folder: an unfinished run needs --resume or --overwrite", "[files][rundir]") {
  TempDir dir;
  const fs::path run = dir / "r";
  WriteText(run / "meta.json", "{\"format\": \"mira-meta-v1\"}");
  WriteText(run / "progress.csv", "a\n1\n");
  CHECK(mira::core::InspectRunDir(run) == RunState::kUnfinished);
  CHECK_THROWS_AS(RunDir::Open(run, RunOpenMode::kNew), mira::core::UsageError);
  CHECK_THROWS_WITH(RunDir::Open(run, RunOpenMode::kNew),
                    Catch::Contains("unfinished run; pass --resume"));
  {
    RunDir resumed = RunDir::Open(run, RunOpenMode::kResume);
    CHECK(resumed.Resuming());
    CHECK(fs::exists(run / "progress.csv"));
  }
  {
    RunDir fresh = RunDir::Open(run, RunOpenMode::kOverwrite);
    CHECK_FALSE(fresh.Resuming());
    CHECK_FALSE(fs::exists(run / "progress.csv"));
    CHECK_FALSE(fs::exists(run / "meta.json"));
  }
}

TEST_CASE("run folder: a finished run needs --overwrite, and --resume leaves it as it is",
          "[files][rundir]") {
  TempDir dir;
  const fs::path run = dir / "r";
  WriteText(run / "meta.json", "{\"format\": \"mira-meta-v1\"}");
  WriteText(run / "summary.json", "{}");
  CHECK(mira::core::InspectRunDir(run) == RunState::kFinished);
  CHECK_THROWS_WITH(RunDir::Open(run, RunOpenMode::kNew),
                    Catch::Contains("finished run (summary.json); pass --overwrite"));
  {
    RunDir done = RunDir::Open(run, RunOpenMode::kResume);
    CHECK(done.Finished());
    CHECK(fs::exists(run / "summary.json"));
  }
  RunDir fresh = RunDir::Open(run, RunOpenMode::kOverwrite);
  CHECK_FALSE(fresh.Finished());
  CHECK_FALSE(fs::exists(run / "summary.json"));
}

TEST_CASE("run folder: a folder that is not a mira run is never emptied or written",
          "[files][rundir]") {
  TempDir dir;
  const fs::path thesis = dir / "thesis";
  WriteText(thesis / "thesis.tex", "\\documentclass{book}");
  WriteText(thesis / "summary.json", "{}");  // not ours either: no meta.json
  CHECK(mira::core::InspectRunDir(thesis) == RunState::kNotARun);
  for (const RunOpenMode mode :
       {RunOpenMode::kNew, RunOpenMode::kResume, RunOpenMode::kOverwrite}) {
    CHECK_THROWS_AS(RunDir::Open(thesis, mode), mira::core::UsageError);
    CHECK_THROWS_WITH(RunDir::Open(thesis, mode),
                      Catch::Contains("is not a mira run folder (no meta.json") &&
                          Catch::Contains("nothing was deleted") && !Catch::Contains("unfinished"));
  }
  CHECK(ReadText(thesis / "thesis.tex") == "\\documentclass{book}");
  CHECK_FALSE(fs::exists(thesis / ".lock"));
  // A meta.json that mira did not write does not make a run either.
  WriteText(dir / "other/meta.json", "{\"title\": \"my data\"}");
  CHECK(mira::core::InspectRunDir(dir / "other") == RunState::kNotARun);
  CHECK_THROWS_WITH(RunDir::Open(dir / "other", RunOpenMode::kOverwrite),
                    Catch::Contains("no \"format\": \"mira-meta-v1\""));
  CHECK(fs::exists(dir / "other/meta.json"));
  // An empty folder is fine, and so is one a run left while writing its first meta.json.
  fs::create_directories(dir / "empty");
  CHECK(mira::core::InspectRunDir(dir / "empty") == RunState::kAbsent);
  WriteText(dir / "killed/meta.json.tmp.123.0", "{\"form");
  {
    RunDir opened = RunDir::Open(dir / "killed", RunOpenMode::kResume);
    CHECK(opened.StateFound() == RunState::kAbsent);
    CHECK(opened.TemporariesRemoved() == 1);
  }
  CHECK_FALSE(fs::exists(dir / "killed/meta.json.tmp.123.0"));
}

TEST_CASE("run folder: a path that is a file is refused", "[files][rundir]") {
  TempDir dir;
  WriteText(dir / "file", "x");
  CHECK_THROWS_WITH(RunDir::Open(dir / "file", RunOpenMode::kNew),
                    Catch::Contains("exists but is not a folder"));
}
