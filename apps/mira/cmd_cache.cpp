// mira cache: the LLM response cache folder: counts (stats), integrity (verify) and clean-up of
// temporary and corrupt files (gc).
#include <fmt/format.h>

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
  std::vector<std::pair<fs::path, std::string>> bad;  // corrupt entries and why
  std::vector<fs::path> temporary;                    // leftovers of killed writers
};

Scan ScanCache(const std::string& dir) {
  if (!fs::is_directory(dir)) throw core::UsageError(dir + ": not a folder");
  Scan scan;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const fs::path& p = entry.path();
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
    scan.bytes += static_cast<int64_t>(text.size());
    scan.with_logprobs += e->choice.logprobs.empty() ? 0 : 1;
    const auto request = nlohmann::json::parse(e->request_json);
    ++scan.by_provider[request.value("provider", std::string("?"))];
  }
  return scan;
}

int RunStats(const std::string& dir) {
  const Scan s = ScanCache(dir);
  std::printf("%s: %lld entries (%lld bytes), %lld with token log-probs, %zu corrupt, %zu "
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
  std::printf("%s: %lld good, %zu corrupt\n", dir.c_str(), static_cast<long long>(s.entries),
              s.bad.size());
  return s.bad.empty() ? kExitOk : kExitRuntime;
}

int RunGc(const std::string& dir) {
  const Scan s = ScanCache(dir);
  size_t removed = 0;
  for (const auto& [path, why] : s.bad) {
    std::error_code ec;
    if (fs::remove(path, ec)) ++removed;
  }
  for (const fs::path& p : s.temporary) {
    std::error_code ec;
    if (fs::remove(p, ec)) ++removed;
  }
  std::printf("%s: removed %zu file(s) (%zu corrupt, %zu temporary); %lld entries kept\n",
              dir.c_str(), removed, s.bad.size(), s.temporary.size(),
              static_cast<long long>(s.entries));
  return kExitOk;
}

}  // namespace

void RegisterCache(CLI::App& app, const GlobalOptions&, VerbRun& run) {
  CLI::App* cmd = app.add_subcommand("cache", "The LLM response cache: stats, verify, gc");
  cmd->require_subcommand(1);
  auto dir = std::make_shared<std::string>();
  for (const char* verb : {"stats", "verify", "gc"}) {
    const std::string v = verb;
    const char* help = v == "stats"    ? "Entries, size and providers of a cache folder"
                       : v == "verify" ? "Recompute every entry's key; list corrupt or truncated "
                                         "entries (exit 1 if any)"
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
}

}  // namespace mira::app
