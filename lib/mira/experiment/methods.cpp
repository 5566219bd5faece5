#include "mira/experiment/methods.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "mira/core/check.h"
#include "mira/env/subgoal.h"
#include "mira/experiment/experiment.h"
#include "mira/memory/oracle.h"
#include "mira/shaping/schedule.h"

namespace mira::experiment {
namespace {

// Which fields each schedule kind reads.
const std::vector<std::pair<std::string, std::vector<std::string>>> kScheduleFields = {
    {"constant", {"start"}},
    {"linear", {"start", "end", "begin_at", "end_at"}},
    {"cosine", {"start", "end", "begin_at", "end_at"}},
    {"exponential", {"start", "end", "begin_at", "half_life"}},
    {"step", {"values", "boundaries"}},
    {"adaptive", {"start", "end", "success_target"}},
};
const std::vector<std::string> kAllScheduleFields = {
    "start", "end", "begin_at", "end_at", "half_life", "values", "boundaries", "success_target"};

// Schedule fields the kind does not read are refused when set in the same layer as the kind,
// and left out of the resolved config; the
// constraint xi <= delta * eta (0 < eta <= 1) is checked over the whole run.
void ResolveShaping(core::Config& c) {
  for (const char* which : {"shaping.xi", "shaping.eta"}) {
    const std::string prefix = which;
    const std::string kind = c.Str(prefix + ".kind");
    const auto fields = std::find_if(kScheduleFields.begin(), kScheduleFields.end(),
                                     [&](const auto& f) { return f.first == kind; });
    MIRA_CHECK(fields != kScheduleFields.end(), "schedule kind without fields");
    for (const std::string& f : kAllScheduleFields) {
      const std::string key = prefix + "." + f;
      const auto& used = fields->second;
      if (std::find(used.begin(), used.end(), f) != used.end()) continue;
      // Set beside the kind that does not use it: a mistake. Set in another layer (a base
      // config written for another kind): left out.
      const bool kind_set = c.IsSet(prefix + ".kind");
      if (c.IsSet(key) && (!kind_set || c.Where(key).file == c.Where(prefix + ".kind").file)) {
        throw c.ErrorAt(key, "is not used by a '" + kind + "' schedule");
      }
      c.Omit(key);
    }
    if (kind == "step") {
      const auto& values = c.FloatList(prefix + ".values");
      const auto& bounds = c.FloatList(prefix + ".boundaries");
      if (values.size() != bounds.size() + 1) {
        throw c.ErrorAt(prefix + ".values",
                        "a step schedule needs one value more than boundaries (" +
                            std::to_string(bounds.size()) + " boundaries, " +
                            std::to_string(values.size()) + " values)");
      }
      for (size_t i = 1; i < bounds.size(); ++i) {
        if (!(bounds[i] > bounds[i - 1])) {
          throw c.ErrorAt(prefix + ".boundaries", "must be strictly ascending");
        }
      }
    }
  }
  const std::string problem = shaping::CheckSchedules(
      ScheduleFrom(c, "shaping.xi"), ScheduleFrom(c, "shaping.eta"), c.Float("shaping.delta"));
  if (!problem.empty()) {
    // Point at a key the configs set (the first of these), else at the xi schedule.
    std::string key = "shaping.xi.kind";
    for (const char* k :
         {"shaping.xi.start", "shaping.xi.values", "shaping.xi.kind", "shaping.eta.start",
          "shaping.eta.values", "shaping.eta.kind", "shaping.delta"}) {
      if (c.IsSet(k) && !c.Omitted(k)) {
        key = k;
        break;
      }
    }
    throw c.ErrorAt(key, problem);
  }
}

// A minibatch larger than the batch it is drawn from.
void CheckMinibatch(core::Config& c) {
  const int64_t batch = c.Int("train.batch_size");
  if (c.Int("ppo.minibatch_size") > batch) {
    throw c.ErrorAt("ppo.minibatch_size",
                    "larger than train.batch_size (" + std::to_string(batch) + ")");
  }
}

void CheckPpo(core::Config& c, const Experiment&) { CheckMinibatch(c); }

void CheckMira(core::Config& c, const Experiment& x) {
  ResolveShaping(c);
  const int sources = (c.Int("memory.oracle_from_stage") >= 0 ? 1 : 0) +
                      (c.Str("memory.init").empty() ? 0 : 1) +
                      (c.Int("llm.offline_queries") > 0 ? 1 : 0);
  if (sources > 1) {
    const char* key =
        c.Int("llm.offline_queries") > 0 ? "llm.offline_queries" : "memory.oracle_from_stage";
    throw c.ErrorAt(key,
                    "a run starts from one prior: set one of memory.init, "
                    "memory.oracle_from_stage and llm.offline_queries");
  }
  if (const int64_t stage = c.Int("memory.oracle_from_stage"); stage >= 0) {
    // The oracle prior covers every training level: refused here, from a few levels' plans,
    // rather than after minutes of building one that would then crawl through training.
    memory::OracleOptions o;
    o.from_stage = static_cast<int>(stage);
    const double segments = memory::EstimateOracleSegments(x.env, x.train_levels, o);
    if (segments > memory::kMaxOracleSegments) {
      const double per_level = segments / static_cast<double>(x.train_levels.size());
      throw c.ErrorAt(
          "memory.oracle_from_stage",
          fmt::format("{}: an oracle prior over the {} levels of env.train_levels would hold "
                      "about {:.0f} segments ({:.1f} a level), more than the {:.0f} a prior "
                      "may hold (utility lookups and graph snapshots grow with them); give "
                      "env.train_levels at most {:.0f} levels, or set "
                      "memory.oracle_from_stage: -1",
                      stage, x.train_levels.size(), segments, per_level, memory::kMaxOracleSegments,
                      std::floor(memory::kMaxOracleSegments / per_level)));
    }
  }
  CheckMinibatch(c);
}

void CheckHrl(core::Config& c, const Experiment&) {
  if (c.Int("llm.offline_queries") == 0 && !c.Bool("hrl.primitive_actions")) {
    throw c.ErrorAt("llm.offline_queries",
                    "0: hrl's options come from the offline answers (ask for some levels, e.g. "
                    "7, or set hrl.primitive_actions: true)");
  }
}

bool Never(const core::Config&) { return false; }
bool Always(const core::Config&) { return true; }
// MIRA asks only for a prior or online questions.
bool MiraAsks(const core::Config& c) {
  return c.Int("llm.offline_queries") > 0 || c.Int("llm.online_budget") > 0;
}

std::vector<MethodInfo> MakeMethods() {
  // MIRA also records each step's symbolic state, subgoal, distance and level.
  const uint64_t mira_recorded = sizeof(env::SymbolicState) + sizeof(env::Subgoal) + 4 + 8;
  return {
      {"random",
       "uniform random actions, the floor every method must beat",
       {},
       false,
       Evaluation::kPolicy,
       0,
       Never,
       nullptr},
      {"ppo", "PPO", {"ppo.", "model."}, true, Evaluation::kPolicy, 0, Never, CheckPpo},
      {"mira",
       "PPO with advantages shaped by the memory graph's utility",
       {"ppo.", "model.", "memory.", "shaping.", "llm."},
       true,
       Evaluation::kPolicy,
       mira_recorded,
       MiraAsks,
       CheckMira},
      {"hrl",
       "PPO over LLM-named skill options",
       {"ppo.", "model.", "llm.", "hrl."},
       true,
       Evaluation::kOptions,
       0,
       Always,
       CheckHrl},
      {"sole_llm",
       "the LLM's plans executed by skills, no learning",
       {"llm.", "skills.", "sole_llm."},
       false,
       Evaluation::kPlans,
       0,
       Always,
       nullptr},
      {"llm_rs",
       "LLM plans as potential-based reward shaping",
       {"ppo.", "model.", "llm.", "skills.", "llm_rs."},
       true,
       Evaluation::kPolicy,
       0,
       Always,
       nullptr},
      {"llm4teach",
       "the LLM as a policy teacher, distilled",
       {"ppo.", "model.", "llm.", "skills.", "llm4teach."},
       true,
       Evaluation::kPolicy,
       0,
       Always,
       nullptr},
  };
}

}  // namespace

const std::vector<MethodInfo>& Methods() {
  static const std::vector<MethodInfo> kMethods = MakeMethods();
  return kMethods;
}

const MethodInfo* FindMethod(const std::string& name) {
  for (const MethodInfo& m : Methods()) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const MethodInfo& DescribeMethod(const std::string& name) {
  const MethodInfo* m = FindMethod(name);
  MIRA_CHECK(m != nullptr, "unknown method '" + name + "'");
  return *m;
}

std::vector<std::string> MethodSections() {
  std::vector<std::string> out;
  for (const MethodInfo& m : Methods()) {
    for (const std::string& s : m.sections) {
      if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
    }
  }
  return out;
}

bool AsksLlm(const Experiment& x) { return DescribeMethod(x.method).asks_llm(x.config); }

}  // namespace mira::experiment
