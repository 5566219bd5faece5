#include "mira/run/sweep.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <functional>
#include <set>

#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/experiment/experiment.h"

namespace mira::run {

namespace fs = std::filesystem;

namespace {

core::ConfigError At(const fs::path& file, const YAML::Node& node, const std::string& what) {
  const YAML::Mark m = node.Mark();
  if (m.line < 0) return core::ConfigError(file.string() + ": " + what);
  return core::ConfigError(
      fmt::format("{}:{}:{}: {}", file.string(), m.line + 1, m.column + 1, what));
}

// A YAML value as `--set` reads it back (flow style: lists as [a, b]).
std::string FlowYaml(const YAML::Node& node) {
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

// key=value pairs of a mapping of overrides, in file order.
std::vector<std::pair<std::string, std::string>> Overrides(const fs::path& file,
                                                           const YAML::Node& map,
                                                           const std::string& where) {
  std::vector<std::pair<std::string, std::string>> out;
  if (!map) return out;
  if (!map.IsMap()) throw At(file, map, where + ": expected a mapping of key.path: value");
  // Nested mappings are sections: {shaping: {xi: {start: 0.1}}} sets shaping.xi.start.
  const std::function<void(const YAML::Node&, const std::string&)> flatten =
      [&](const YAML::Node& m, const std::string& prefix) {
        for (const auto& item : m) {
          const std::string key = prefix + item.first.as<std::string>();
          if (key == "seed" || key == "variant") {
            throw At(file, item.first, where + ": '" + key + "' is set by the sweep itself");
          }
          if (item.second.IsMap()) {
            flatten(item.second, key + ".");
          } else {
            out.emplace_back(key, FlowYaml(item.second));
          }
        }
      };
  flatten(map, "");
  return out;
}

// A dotted key without its section ("llm.online_budget" -> "online_budget",
// "shaping.xi.start" -> "xi.start").
std::string Short(const std::string& key) {
  const size_t dot = key.find('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

// A variant name made safe for a folder name.
std::string FolderSafe(std::string s) {
  for (char& c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
    if (!ok) c = '_';
  }
  return s;
}

}  // namespace

std::string ShellQuote(const std::string& word) {
  if (!word.empty() &&
      word.find_first_not_of(
          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_./=:,+@%-") ==
          std::string::npos) {
    return word;
  }
  std::string out = "'";
  for (char c : word) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

Sweep LoadSweep(const fs::path& file, const SweepOverrides& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(core::ReadFile(file));
  } catch (const YAML::Exception& e) {
    throw core::ConfigError(file.string() + ": " + e.what());
  } catch (const core::RuntimeError& e) {
    throw core::ConfigError(e.what());
  }
  if (!root.IsMap()) throw core::ConfigError(file.string() + ": a sweep file is a mapping");
  static const std::set<std::string> kKeys = {"sweep", "base", "runs_root", "seeds",
                                              "set",   "grid", "variants"};
  for (const auto& item : root) {
    const std::string key = item.first.as<std::string>();
    if (!kKeys.count(key)) {
      throw At(file, item.first,
               "unknown key '" + key +
                   "' (expected sweep, base, runs_root, seeds, set, grid, "
                   "variants)");
    }
  }
  Sweep s;
  try {
    s.name = root["sweep"] ? root["sweep"].as<std::string>() : file.stem().string();
    if (!root["base"]) throw core::ConfigError(file.string() + ": no 'base' config");
    s.base = file.parent_path() / root["base"].as<std::string>();
    if (root["runs_root"]) s.runs_root = root["runs_root"].as<std::string>();
    if (!overrides.runs_root.empty()) s.runs_root = overrides.runs_root;
    std::vector<unsigned long long> seeds = {0};
    if (const YAML::Node n = root["seeds"]) {
      seeds.clear();
      if (n.IsScalar()) {
        const long long count = n.as<long long>();
        if (count < 1 || count > 100000) throw At(file, n, "seeds: a count from 1 to 100000");
        for (long long k = 0; k < count; ++k) seeds.push_back(static_cast<unsigned long long>(k));
      } else if (n.IsSequence() && n.size() > 0) {
        for (const auto& v : n) seeds.push_back(v.as<unsigned long long>());
      } else {
        throw At(file, n, "seeds: a list of seeds or a count");
      }
    }
    if (overrides.seeds > 0) {
      seeds.clear();
      for (int k = 0; k < overrides.seeds; ++k) seeds.push_back(static_cast<unsigned long long>(k));
    }
    const auto common = Overrides(file, root["set"], "set");
    // The command line's --set comes after everything the file sets (its set, variants and
    // grid), so it wins, as a --set does everywhere else.
    std::vector<std::pair<std::string, std::string>> command_line;
    for (const std::string& set : overrides.sets) {
      const size_t eq = set.find('=');
      if (eq == std::string::npos || eq == 0) {
        throw core::ConfigError("--set " + set + ": expected key.path=value");
      }
      const std::string key = set.substr(0, eq);
      if (key == "seed" || key == "variant") {
        throw core::ConfigError("--set " + set + ": '" + key + "' is set by the sweep itself" +
                                (key == "seed" ? " (use --seeds N)" : ""));
      }
      command_line.emplace_back(key, set.substr(eq + 1));
    }
    // Runs go to <runs_root>/<sweep name>/<variant>/seed<k> unless `set` names the experiment.
    bool names_experiment = false;
    for (const auto& [k, value] : common) names_experiment = names_experiment || k == "experiment";
    for (const auto& [k, value] : command_line) {
      names_experiment = names_experiment || k == "experiment";
    }

    // Named variants (one unnamed one when there are none).
    struct Variant {
      std::string name;
      std::vector<std::pair<std::string, std::string>> sets;
    };
    std::vector<Variant> variants;
    if (const YAML::Node list = root["variants"]) {
      if (!list.IsSequence() || list.size() == 0) throw At(file, list, "variants: a list");
      for (const auto& v : list) {
        if (!v.IsMap() || !v["name"]) throw At(file, v, "variants: each needs a 'name'");
        for (const auto& item : v) {
          const std::string k = item.first.as<std::string>();
          if (k != "name" && k != "set") {
            throw At(file, item.first, "variants: unknown key '" + k + "' (expected name, set)");
          }
        }
        variants.push_back({v["name"].as<std::string>(), Overrides(file, v["set"], "variants")});
      }
    } else {
      variants.push_back({"", {}});
    }
    // The grid's combinations, first key slowest.
    std::vector<std::vector<std::pair<std::string, std::string>>> combos = {{}};
    if (const YAML::Node grid = root["grid"]) {
      if (!grid.IsMap() || grid.size() == 0)
        throw At(file, grid, "grid: a mapping of key: [values]");
      for (const auto& item : grid) {
        const std::string key = item.first.as<std::string>();
        if (key == "seed" || key == "variant") {
          throw At(file, item.first, "grid: '" + key + "' is set by the sweep itself");
        }
        if (!item.second.IsSequence() || item.second.size() == 0) {
          throw At(file, item.second, "grid: " + key + ": a non-empty list of values");
        }
        std::vector<std::vector<std::pair<std::string, std::string>>> next;
        for (const auto& c : combos) {
          for (const auto& v : item.second) {
            auto extended = c;
            extended.emplace_back(key, FlowYaml(v));
            next.push_back(std::move(extended));
          }
        }
        combos = std::move(next);
      }
    }
    std::set<std::string> names;
    for (const Variant& v : variants) {
      for (const auto& combo : combos) {
        std::string name = v.name;
        for (const auto& [k, value] : combo) {
          if (!name.empty()) name += "_";
          name += Short(k) + "-" + value;
        }
        name = FolderSafe(name);
        if (!names.insert(name).second) {
          throw core::ConfigError(file.string() + ": two variants are both named '" + name + "'");
        }
        for (unsigned long long seed : seeds) {
          SweepJob job;
          job.variant = name;
          job.seed = seed;
          for (const auto& [k, value] : common) job.sets.push_back(k + "=" + value);
          for (const auto& [k, value] : v.sets) job.sets.push_back(k + "=" + value);
          for (const auto& [k, value] : combo) job.sets.push_back(k + "=" + value);
          for (const auto& [k, value] : command_line) job.sets.push_back(k + "=" + value);
          if (!names_experiment) job.sets.push_back("experiment=" + FolderSafe(s.name));
          if (!name.empty()) job.sets.push_back("variant=" + name);
          job.sets.push_back("seed=" + std::to_string(seed));
          s.jobs.push_back(std::move(job));
        }
      }
    }
  } catch (const YAML::Exception& e) {
    throw core::ConfigError(file.string() + ": " + e.what());
  }
  // Every run's config must load: a typo fails here, not hours into a cluster job. (Quietly:
  // the runs themselves warn about what they ignore.)
  const spdlog::level::level_enum level = spdlog::get_level();
  spdlog::set_level(std::max(level, spdlog::level::err));
  struct Restore {
    spdlog::level::level_enum level;
    ~Restore() { spdlog::set_level(level); }
  } restore{level};
  std::set<std::string> checked;
  for (const SweepJob& job : s.jobs) {
    std::string key;
    for (const std::string& set : job.sets) {
      if (set.rfind("seed=", 0) != 0) key += set + "\n";
    }
    if (!checked.insert(key).second) continue;
    try {
      (void)experiment::LoadExperiment(s.base, job.sets);
    } catch (const core::ConfigError& e) {
      throw core::ConfigError(
          fmt::format("{}: variant '{}': {}", file.string(), job.variant, e.what()));
    }
  }
  return s;
}

std::vector<std::string> JobCommands(const Sweep& sweep, const std::string& mira) {
  std::vector<std::string> out;
  std::string base = sweep.base.lexically_normal().string();
  for (const SweepJob& job : sweep.jobs) {
    std::string line = ShellQuote(mira) + " train " + ShellQuote(base);
    for (const std::string& set : job.sets) line += " --set " + ShellQuote(set);
    line += " --runs-root " + ShellQuote(sweep.runs_root) + " --resume --progress none";
    out.push_back(std::move(line));
  }
  return out;
}

std::string SlurmScript(const Sweep& sweep, const std::vector<std::string>& commands,
                        const fs::path& workdir, const std::vector<std::string>& sbatch_options,
                        const fs::path& log_dir, int cpus_per_task) {
  std::string out = "#!/bin/bash\n";
  out += "# Slurm array job for sweep '" + sweep.name + "' (written by mira sweep --emit slurm):\n";
  out += "# task i runs job line i; run folders are idempotent, so submitting it again skips\n";
  out += "# finished runs and resumes unfinished ones.\n";
  out += "#SBATCH --job-name=" + FolderSafe(sweep.name) + "\n";
  out += fmt::format("#SBATCH --array=0-{}\n", commands.empty() ? 0 : commands.size() - 1);
  out += fmt::format("#SBATCH --cpus-per-task={}\n", cpus_per_task);
  out += "#SBATCH --output=" + (log_dir / "%x_%A_%a.out").string() + "\n";
  for (const std::string& o : sbatch_options) out += "#SBATCH " + o + "\n";
  out += "set -euo pipefail\n";
  out += "jobs=(\n";
  for (const std::string& c : commands) out += "  " + ShellQuote(c) + "\n";
  out += ")\n";
  out += "cd " + ShellQuote(workdir.string()) + "\n";
  out += "exec bash -c \"${jobs[$SLURM_ARRAY_TASK_ID]}\"\n";
  return out;
}

}  // namespace mira::run
