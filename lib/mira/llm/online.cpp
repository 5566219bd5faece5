#include "mira/llm/online.h"

#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <utility>

#include "mira/env/subgoal.h"
#include "mira/env/text.h"
#include "mira/llm/offline.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"

namespace mira::llm {

std::string DescribeViews(const env::EnvParams& params, uint64_t level,
                          std::span<const env::SymbolicState> states) {
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  std::string out;
  for (size_t i = 0; i < states.size(); ++i) {
    e->Reset(level);
    if (!e->PlaceAgent(states[i]).empty()) continue;
    out += fmt::format("View {} of {}:\n{}\n", i + 1, states.size(), env::DescribeView(*e));
  }
  return out;
}

bool TriggerOnEpisode(TriggerState& state, const TriggerOptions& options, const EpisodeSummary& e,
                      bool may_ask) {
  ++state.since_query;
  bool due = false;
  if (options.per_stage) {
    if (e.success) {
      state.stage_streaks.clear();  // every stage it passed was done
    } else if (e.stage_zero) {
      due = ++state.stage_streaks[e.last_stage] >= options.streak;
    } else {
      state.stage_streaks.erase(e.last_stage);
    }
  } else {
    state.zero_streak = e.episode_zero ? state.zero_streak + 1 : 0;
    due = state.zero_streak >= options.streak;
  }
  if (!due || !may_ask || state.since_query < options.cooldown) return false;
  state.since_query = 0;
  if (options.per_stage) {
    state.stage_streaks.erase(e.last_stage);
  } else {
    state.zero_streak = 0;
  }
  return true;
}

bool TargetInView(const env::SymbolicState& s, env::Pos target, bool has_direction) {
  if (!has_direction) return true;
  const int dx = target.x - s.x, dy = target.y - s.y;
  int ahead = 0, right = 0;
  switch (s.dir & 3) {
    case 0: ahead = dx, right = dy; break;
    case 1: ahead = dy, right = -dx; break;
    case 2: ahead = -dx, right = -dy; break;
    default: ahead = -dy, right = dx; break;
  }
  return ahead >= 0 && ahead < env::kViewSize && right >= -env::kViewSize / 2 &&
         right <= env::kViewSize / 2 && (ahead != 0 || right != 0);
}

std::vector<int> ViewsOfTarget(std::span<const env::SymbolicState> states, env::Pos target,
                               bool has_direction, int max_views) {
  std::vector<int> seen;
  for (int i = static_cast<int>(states.size()) - 1;
       i >= 0 && static_cast<int>(seen.size()) < max_views; --i) {
    if (target.x >= 0 && TargetInView(states[i], target, has_direction)) seen.push_back(i);
  }
  if (seen.empty()) {
    for (int i = static_cast<int>(states.size()) - 1;
         i >= 0 && static_cast<int>(seen.size()) < max_views; --i) {
      seen.push_back(i);
    }
  }
  std::reverse(seen.begin(), seen.end());
  return seen;
}

int GraftPlan(const OnlineAnswer& plan, const env::EnvParams& params, uint64_t level,
              const env::SymbolicState& start, double confidence, memory::Graph& graph,
              memory::Frame frame) {
  if (plan.kind != OnlineAnswer::Kind::kPlan) return 0;
  int cut = 0;
  std::vector<memory::Step> steps =
      ReplaySuggestion(params, level, start, /*doors_given=*/true, plan.actions, &cut);
  if (steps.empty()) return 0;
  // Cut into subgoal phases with r̂ on a scratch graph that shares the subgoal nodes.
  memory::Graph scratch;
  for (const memory::GoalNode& g : graph.Goals()) scratch.AddGoal(g);
  memory::Segment s;
  s.level = level;
  s.source = memory::Source::kOnlineLlm;
  s.confidence = confidence;
  s.r_hat = memory::kRHatUnknown;
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  e->Reset(level);
  e->PlaceAgent(start);
  s.zeta = plan.subgoal.empty() ? scratch.EnsureSubgoal(env::CurrentSubgoal(*e))
                                : scratch.EnsureSubgoal(plan.subgoal);
  s.steps = std::move(steps);
  scratch.Insert(std::move(s));
  memory::PrepareGraph(scratch, params, "online plan");
  if (frame == memory::Frame::kTarget) memory::AnchorToTargets(scratch, params);
  for (const memory::GoalNode& g : scratch.Goals()) {
    if (!graph.FindGoal(g.id)) graph.AddGoal(g);
  }
  int added = 0;
  for (const memory::Segment& piece : scratch.Segments()) {
    // Kept even without progress (r̂ 0: it then adds no utility and is pruned in time), so the
    // graph shows every answer that came through.
    graph.AddNode(piece);
    ++added;
  }
  return added;
}

OnlineGuide::OnlineGuide(const env::EnvParams& params, PromptTemplate prompt,
                         const OnlineOptions& options)
    : params_(params), prompt_(std::move(prompt)), options_(options) {}

void OnlineGuide::AfterBatch(const shaping::AgentTrace& trace,
                             const std::vector<shaping::PhaseRun>& runs,
                             const std::vector<float>& u, double xi, double progress, Client& first,
                             Client* late, memory::Graph& graph, Injection& injection) {
  size_t k = 0;
  while (k < runs.size()) {
    // One episode: runs [k, e].
    size_t e = k;
    while (e < runs.size() && !runs[e].last_in_episode) ++e;
    if (e == runs.size()) break;  // its episode goes on in the next batch
    const int begin = runs[k].begin, end = runs[e].end;
    k = e + 1;
    if (!runs[e].episode_ended) continue;
    const shaping::PhaseRun& last = runs[e];
    EpisodeSummary summary;
    summary.success = last.episode_success;
    summary.last_stage = last.subgoal.stage;
    summary.stage_zero = true;
    for (int t = last.begin; t < last.end && summary.stage_zero; ++t) {
      summary.stage_zero = u[t] == 0.0f;
    }
    summary.episode_zero = summary.stage_zero;
    for (int t = begin; t < end && summary.episode_zero; ++t) summary.episode_zero = u[t] == 0.0f;
    const int64_t asked =
        first.Counters().queries_online + (late ? late->Counters().queries_online : 0);
    const bool may_ask = asked < options_.budget && xi >= options_.min_xi;
    if (!TriggerOnEpisode(trigger_, options_.trigger, summary, may_ask)) continue;
    const uint64_t level = trace.levels[end - 1];
    std::vector<env::SymbolicState> views;
    if (options_.trigger.per_stage) {
      const std::span<const env::SymbolicState> run_states(trace.states.data() + last.begin,
                                                           last.Length());
      for (int i :
           ViewsOfTarget(run_states, last.subgoal.target, options_.has_direction, options_.views)) {
        views.push_back(run_states[i]);
      }
    } else {
      const int from = std::max(begin, end - options_.views);
      views.assign(trace.states.begin() + from, trace.states.begin() + end);
    }
    const std::string prompt = Render(prompt_, {{"views", DescribeViews(params_, level, views)}});
    Client& teacher = late != nullptr && progress >= options_.switch_at ? *late : first;
    const Screened answer =
        teacher.Ask(prompt, prompt_.hash, true, [&](const std::string& t, std::string* why) {
          const auto a = ParseOnlineAnswer(t, params_.name, why);
          return a ? std::optional<std::string>(Canonical(*a)) : std::nullopt;
        });
    if (!answer.accepted) continue;
    std::string why;
    const auto parsed = ParseOnlineAnswer(answer.text, params_.name, &why);
    if (!parsed) continue;
    if (parsed->kind == OnlineAnswer::Kind::kPlan) {
      grafts_ += GraftPlan(*parsed, params_, level, views.back(),
                           std::clamp(answer.confidence, 0.0, 1.0), graph, options_.frame);
      continue;
    }
    // A situation injection has its own lifetime (until the stage is completed, fading by
    // llm.injection_half_life); the all-envs one fades with xi.
    const bool situation = injection.Scope() == InjectionOptions::Scope::kSituation;
    const double scale = situation ? 1.0 : (options_.xi0 > 0.0 ? xi / options_.xi0 : 0.0);
    const double penalty = std::min(options_.penalty_cap, options_.penalty * scale);
    if (penalty > 0.0) injection.Start(level, last.subgoal.stage, parsed->actions, penalty);
  }
}

}  // namespace mira::llm
