#include "mira/memory/segments.h"

#include <fmt/format.h>

#include <algorithm>

#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/env/minigrid.h"
#include "mira/env/subgoal.h"
#include "mira/memory/graph_file.h"

namespace mira::memory {

double SegmentReward(int d_start, int d_end, int length) {
  if (d_start <= 0 || length <= 0) return 0.0;
  const double progress =
      d_end < 0 ? 0.0 : std::clamp(1.0 - static_cast<double>(d_end) / d_start, 0.0, 1.0);
  const double efficiency = std::min(1.0, static_cast<double>(d_start) / length);
  return progress * efficiency;
}

std::vector<PhasePiece> ReplaySegment(const Segment& s, const env::EnvParams& params,
                                      const std::string& where) {
  if (!s.level) throw core::RuntimeError(where + ": a segment of any level cannot be replayed");
  const auto env = env::MakeEnv(env::DeterministicParams(params));
  env->Reset(*s.level);
  const bool has_dir = env::DescribeEnv(params.name).has_direction;
  if (std::string err = env->PlaceAgent(s.steps.front().state); !err.empty()) {
    throw core::RuntimeError(where + ", step 1: " + err +
                             " (a graph of another level or grid size?)");
  }
  std::vector<PhasePiece> pieces;
  int d_start = 0;
  for (size_t k = 0; k < s.steps.size(); ++k) {
    const Step& step = s.steps[k];
    const env::SymbolicState now = env->Symbolic();
    if (now.x != step.state.x || now.y != step.state.y || (has_dir && now.dir != step.state.dir)) {
      throw core::RuntimeError(fmt::format(
          "{}, step {}: the actions lead to ({}, {}) facing {}, the step says ({}, {}) facing {}",
          where, k + 1, now.x, now.y, now.dir, step.state.x, step.state.y, step.state.dir));
    }
    if (step.action < 0 || step.action >= env->NumActions()) {
      throw core::RuntimeError(fmt::format("{}, step {}: action {} is not one of the env's {}",
                                           where, k + 1, step.action, env->NumActions()));
    }
    const env::Subgoal sub = env::CurrentSubgoal(*env);
    if (pieces.empty() || pieces.back().subgoal.stage != sub.stage) {
      if (!pieces.empty()) {
        PhasePiece& prev = pieces.back();
        prev.completed = sub.stage > prev.subgoal.stage;
        const int d_end = prev.completed ? 0 : env::PhaseCompletionDistance(*env, prev.subgoal);
        prev.r_hat = SegmentReward(d_start, d_end, static_cast<int>(prev.steps.size()));
      }
      pieces.push_back({sub, {}, 0.0, false});
      d_start = env::PhaseCompletionDistance(*env, sub);
    }
    Step recorded;
    recorded.state = now;
    recorded.action = step.action;
    pieces.back().steps.push_back(recorded);
    if (env->Done()) {
      throw core::RuntimeError(
          fmt::format("{}, step {}: the episode is already over here", where, k + 1));
    }
    const env::StepResult r = env->Step(step.action);
    if ((r.terminated || r.truncated) && k + 1 < s.steps.size()) {
      throw core::RuntimeError(
          fmt::format("{}, step {}: the episode ends here ({}), {} step(s) "
                      "before the segment does",
                      where, k + 1, r.reward > 0 ? "success" : "failure", s.steps.size() - k - 1));
    }
    if (k + 1 == s.steps.size()) {
      PhasePiece& last = pieces.back();
      const env::Subgoal after = env::CurrentSubgoal(*env);
      last.completed = env::IsSuccess(r.terminated, r.reward) ||
                       (!env->Done() && after.stage > last.subgoal.stage);
      const int d_end = last.completed
                            ? 0
                            : (env->Done() ? -1 : env::PhaseCompletionDistance(*env, last.subgoal));
      last.r_hat = SegmentReward(d_start, d_end, static_cast<int>(last.steps.size()));
    }
  }
  return pieces;
}

void PrepareGraph(Graph& graph, const env::EnvParams& params, const std::string& name) {
  const auto probe = env::MakeEnv(params);
  const int num_actions = probe->NumActions();
  Graph out;
  for (const GoalNode& g : graph.Goals()) out.AddGoal(g);
  out.SetClocks(graph.EpisodeClock(), graph.LevelClocks(), graph.StageClocks());
  out.SetTargetClock(graph.GetTargetClock());
  out.SetNextId(graph.NextId());
  out.Counters() = graph.Counters();
  for (const Segment& s : graph.Segments()) {
    const std::string where = fmt::format("{}: segment {}", name, s.id);
    for (size_t k = 0; k < s.steps.size(); ++k) {
      if (s.steps[k].action >= num_actions) {
        throw core::RuntimeError(fmt::format("{}, step {}: action {} is not one of {}'s {}", where,
                                             k + 1, s.steps[k].action, params.name, num_actions));
      }
    }
    if (!s.level || s.frame == Frame::kTarget) {
      // Not replayable on one level: kept as the file gives it.
      if (s.r_hat == kRHatUnknown) {
        throw core::RuntimeError(where + (s.level
                                              ? ": a target-frame segment needs its \"r_hat\""
                                              : ": a segment of any level needs its \"r_hat\""));
      }
      Segment copy = s;
      for (Step& st : copy.steps) {
        if (st.state.num_doors == kLevelDoors) st.state.num_doors = 0;
      }
      out.Insert(std::move(copy));
      continue;
    }
    std::vector<PhasePiece> pieces = ReplaySegment(s, params, where);
    if (pieces.size() == 1) {
      Segment copy = s;
      copy.steps = std::move(pieces.front().steps);
      if (copy.r_hat == kRHatUnknown) copy.r_hat = pieces.front().r_hat;
      out.Insert(std::move(copy));
      continue;
    }
    // One segment per phase: the last keeps the segment's id and ζ, earlier ones get new ids
    // (above every id of the file: `out` starts from its next_id).
    for (size_t p = 0; p < pieces.size(); ++p) {
      Segment piece = s;
      piece.id = p + 1 == pieces.size() ? s.id : 0;
      piece.steps = std::move(pieces[p].steps);
      piece.r_hat = pieces[p].r_hat;
      if (p + 1 < pieces.size()) piece.zeta = out.EnsureSubgoal(pieces[p].subgoal);
      out.Insert(std::move(piece));
    }
  }
  graph = std::move(out);
}

bool AnchorSegment(Segment& s, const env::Subgoal& subgoal) {
  if (s.frame == Frame::kTarget) return true;
  if (subgoal.target.x < 0 || subgoal.target.y < 0) return false;
  for (Step& step : s.steps) {
    step.state.x -= subgoal.target.x;
    step.state.y -= subgoal.target.y;
  }
  s.frame = Frame::kTarget;
  s.anchor = subgoal.stage;
  return true;
}

int AnchorToTargets(Graph& graph, const env::EnvParams& params) {
  const auto env = env::MakeEnv(env::DeterministicParams(params));
  Graph out;
  for (const GoalNode& g : graph.Goals()) out.AddGoal(g);
  out.SetClocks(graph.EpisodeClock(), graph.LevelClocks(), graph.StageClocks());
  out.SetTargetClock(graph.GetTargetClock());
  out.SetNextId(graph.NextId());
  out.Counters() = graph.Counters();
  int anchored = 0;
  for (Segment s : graph.Segments()) {
    if (s.frame == Frame::kLevel && s.level) {
      env->Reset(*s.level);
      const std::string err = env->PlaceAgent(s.steps.front().state);
      MIRA_CHECK(err.empty(), "AnchorToTargets: a prepared segment no longer fits its level");
      const bool moved = AnchorSegment(s, env::CurrentSubgoal(*env));
      anchored += moved ? 1 : 0;
    }
    out.Insert(std::move(s));
  }
  graph = std::move(out);
  return anchored;
}

bool OfferAgentPhase(Graph& graph, AgentPhase phase, const std::string& final_goal,
                     const AgentSegmentOptions& options) {
  const double r_hat = SegmentReward(phase.distance, 0, static_cast<int>(phase.steps.size()));
  if (r_hat < options.min_r_hat) return false;
  Segment c;
  c.zeta = phase.final_goal ? final_goal : graph.EnsureSubgoal(phase.subgoal);
  c.level = phase.level;
  c.r_hat = r_hat;
  c.confidence = 1.0;
  c.source = Source::kAgent;
  c.steps = std::move(phase.steps);
  if (options.frame == Frame::kTarget) AnchorSegment(c, phase.subgoal);
  bool revalidates = false;
  if (const Segment* best = graph.Best(c.level, c.zeta)) {
    for (const auto& [segment, fraction] : phase.followed) {
      if (segment == best->id && fraction >= options.validate_fraction) revalidates = true;
    }
  }
  graph.Offer(std::move(c), revalidates, options.maintenance);
  return true;
}

}  // namespace mira::memory
