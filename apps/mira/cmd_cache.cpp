// mira cache: the LLM response cache folder: counts (stats), integrity (verify), clean-up of
// temporary and corrupt files (gc), and moving entries as one file (export, import).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/llm/cache.h"

namespace mira::app {
namespace {

namespace fs = std::filesystem;

struct Scan {
  int64_t entries = 0;
  int64_t bytes = 0;
  int64_t with_logprobs = 0;
  std::map<std::string, int64_t> by_provider;
  int64_t unchecked = 0;  // good entries written before entries carried a checksum
  std::vector<std::pair<fs::path, std::string>> bad;  // corrupt entries and why
  std::vector<fs::path> temporary;                    // leftovers of killed writers
};

// The files of a cache's entry folders (<2 hex digits>/), sorted; nothing else in `dir` is
// looked at, so no verb ever counts, exports or removes a file the cache did not write there.
std::vector<fs::path> CacheFiles(const std::string& dir) {
  if (!fs::is_directory(dir)) throw core::UsageError(dir + ": not a folder");
  if (!llm::IsCacheFolder(dir)) {
    throw core::UsageError(dir + ": not a mira LLM cache folder (no " +
                           std::string(llm::kCacheMarker) +
                           " marker and no entries <2 hex digits>/<key>.json); nothing was "
                           "checked or changed");
  }
  std::vector<fs::path> files;
  for (const auto& sub : fs::directory_iterator(dir)) {
    const std::string name = sub.path().filename().string();
    if (!sub.is_directory() || name.size() != 2 ||
        name.find_first_not_of("0123456789abcdef") != std::string::npos) {
      continue;
    }
    for (const auto& entry : fs::directory_iterator(sub.path())) {
      if (entry.is_regular_file()) files.push_back(entry.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

Scan ScanCache(const std::string& dir) {
  Scan scan;
  for (const fs::path& p : CacheFiles(dir)) {
    const std::string name = p.filename().string();
    if (name.rfind(".tmp", 0) == 0) {
      scan.temporary.push_back(p);
      continue;
    }
    if (p.extension() != ".json") continue;
    std::string why;
    const std::string text = core::ReadFile(p);
    const auto e = llm::ParseCacheEntry(text, &why);
    if (!e) {
      scan.bad.emplace_back(p, why);
      continue;
    }
    if (p.stem().string() != e->key) {
      scan.bad.emplace_back(p, "file name does not match its key " + e->key);
      continue;
    }
    ++scan.entries;
    scan.unchecked += e->checked ? 0 : 1;
    scan.bytes += static_cast<int64_t>(text.size());
    scan.with_logprobs += e->choice.logprobs.empty() ? 0 : 1;
    const auto request = nlohmann::json::parse(e->request_json);
    ++scan.by_provider[request.value("provider", std::string("?"))];
  }
  return scan;
}

int RunStats(const std::string& dir) {
  const Scan s = ScanCache(dir);
  std::printf(
      "%s: %lld entries (%lld bytes), %lld with token log-probs, %zu corrupt, %zu "
      "temporary\n",
      dir.c_str(), static_cast<long long>(s.entries), static_cast<long long>(s.bytes),
      static_cast<long long>(s.with_logprobs), s.bad.size(), s.temporary.size());
  for (const auto& [provider, n] : s.by_provider) {
    std::printf("  %s: %lld\n", provider.c_str(), static_cast<long long>(n));
  }
  return kExitOk;
}

int RunVerify(const std::string& dir) {
  const Scan s = ScanCache(dir);
  for (const auto& [path, why] : s.bad) std::printf("corrupt: %s: %s\n", path.c_str(), why.c_str());
  // Entries older than checksums pass on their key alone: counted apart, not called corrupt.
  std::printf(
      "%s: %lld good, %zu corrupt, %lld unchecked (written before entries carried a "
      "checksum: only their key was checked)\n",
      dir.c_str(), static_cast<long long>(s.entries), s.bad.size(),
      static_cast<long long>(s.unchecked));
  return s.bad.empty() ? kExitOk : kExitRuntime;
}

int RunGc(const std::string& dir) {
  const Scan s = ScanCache(dir);
  size_t removed = 0;
  for (const auto& [path, why] : s.bad) {
    std::error_code ec;
    if (fs::remove(path, ec)) ++removed;
  }
  // A writer holds its temporary file for milliseconds; one older than a minute was left by a
  // killed process. Younger ones may belong to a run writing now (sweeps share a cache).
  size_t temporary = 0;
  const auto now = fs::file_time_type::clock::now();
  for (const fs::path& p : s.temporary) {
    std::error_code ec;
    const auto written = fs::last_write_time(p, ec);
    if (ec || now - written < std::chrono::minutes(1)) continue;
    if (fs::remove(p, ec)) ++removed, ++temporary;
  }
  std::printf("%s: removed %zu file(s) (%zu corrupt, %zu temporary); %lld entries kept\n",
              dir.c_str(), removed, s.bad.size(), temporary, static_cast<long long>(s.entries));
  return kExitOk;
}

// Every good entry as one JSON line (sorted by key), to move or archive a cache as one file.
int RunExport(const std::string& dir, const std::string& out) {
  const Scan s = ScanCache(dir);
  std::vector<std::pair<std::string, std::string>> lines;
  for (const fs::path& p : CacheFiles(dir)) {
    if (p.extension() != ".json") continue;
    std::string why;
    const std::string text = core::ReadFile(p);
    const auto e = llm::ParseCacheEntry(text, &why);
    if (!e || p.stem().string() != e->key) continue;
    lines.emplace_back(e->key, nlohmann::json::parse(text).dump());
  }
  std::sort(lines.begin(), lines.end());
  std::string text;
  for (const auto& [key, line] : lines) text += line + "\n";
  core::WriteFileAtomic(out, text);
  std::printf("%s: %zu entries exported to %s (%zu corrupt skipped)\n", dir.c_str(), lines.size(),
              out.c_str(), s.bad.size());
  return kExitOk;
}

// Adds the entries of an export file to a cache folder; each is checked (its key must be its
// request's) and written as the cache writes, so a running sweep may share the folder.
int RunImport(const std::string& file, const std::string& dir) {
  const llm::ResponseCache cache(dir, llm::CacheMode::kReadWrite);
  const std::string text = core::ReadFile(file);
  size_t line_no = 0, added = 0, present = 0, bad = 0;
  size_t from = 0;
  while (from < text.size()) {
    size_t end = text.find('\n', from);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(from, end - from);
    from = end + 1;
    ++line_no;
    if (line.empty()) continue;
    std::string why;
    const auto e = llm::ParseCacheEntry(line, &why);
    if (!e) {
      std::fprintf(stderr, "%s:%zu: skipped: %s\n", file.c_str(), line_no, why.c_str());
      ++bad;
      continue;
    }
    if (cache.Get(e->key)) {
      ++present;
      continue;
    }
    cache.Put(*e);
    ++added;
  }
  std::printf("%s: %zu entries added to %s, %zu already there, %zu refused\n", file.c_str(), added,
              dir.c_str(), present, bad);
  return bad == 0 ? kExitOk : kExitRuntime;
}

}  // namespace

void RegisterCache(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd =
      app.add_subcommand("cache", "The LLM response cache: stats, verify, gc, export, import");
  cmd->require_subcommand(1);
  auto dir = std::make_shared<std::string>();
  for (const char* verb : {"stats", "verify", "gc"}) {
    const std::string v = verb;
    const char* help = v == "stats"    ? "Entries, size and providers of a cache folder"
                       : v == "verify" ? "Recompute every entry's key and checksum; list corrupt, "
                                         "edited or truncated entries (exit 1 if any; exit 2 "
                                         "for a folder that is not a cache). Entries written "
                                         "before checksums are counted as unchecked"
                                       : "Remove corrupt entries and temporary files of killed "
                                         "writers";
    CLI::App* sub = cmd->add_subcommand(v, help);
    sub->add_option("dir", *dir, "Cache folder (llm.cache_dir)")->required();
    sub->callback([dir, v, &run] {
      run = [dir, v] {
        return v == "stats" ? RunStats(*dir) : v == "verify" ? RunVerify(*dir) : RunGc(*dir);
      };
    });
  }
  auto from = std::make_shared<std::string>();
  auto to = std::make_shared<std::string>();
  CLI::App* exp = cmd->add_subcommand("export", "Write every good entry as one JSON-lines file");
  exp->add_option("dir", *from, "Cache folder")->required();
  exp->add_option("file", *to, "Output file (JSON lines, sorted by key)")->required();
  exp->callback([from, to, &run] { run = [from, to] { return RunExport(*from, *to); }; });
  CLI::App* imp = cmd->add_subcommand(
      "import", "Add the entries of an export file to a cache folder (each one checked)");
  imp->add_option("file", *from, "Export file")->required()->check(CLI::ExistingFile);
  imp->add_option("dir", *to, "Cache folder")->required();
  imp->callback([from, to, &run] { run = [from, to] { return RunImport(*from, *to); }; });
}

}  // namespace mira::app
