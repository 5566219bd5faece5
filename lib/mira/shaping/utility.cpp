#include "mira/shaping/utility.h"

#include <algorithm>
#include <map>

#include "mira/core/check.h"
#include "mira/rl/gae.h"

namespace mira::shaping {

double Similarity(const memory::Step& agent, const memory::Step& node, const SimilarityLevels& l) {
  const bool same_cell = agent.state.x == node.state.x && agent.state.y == node.state.y;
  const bool same_action = agent.action == node.action;
  if (!l.use_direction) return same_cell && same_action ? l.high : 0.0;
  if (same_cell && same_action) return agent.state.dir == node.state.dir ? l.high : l.mid;
  const int turn = (agent.state.dir - node.state.dir + 4) & 3;
  if (turn != 2) return l.low;  // 0, 1 or 3: at most one turn apart
  return 0.0;
}

std::vector<PhaseRun> PhaseRuns(const AgentTrace& trace) {
  const int n = trace.Size();
  MIRA_CHECK(static_cast<int>(trace.states.size()) == n &&
                 static_cast<int>(trace.subgoals.size()) == n &&
                 static_cast<int>(trace.levels.size()) == n && static_cast<int>(trace.ends.size()) == n,
             "AgentTrace: spans of different sizes (was the rollout recorded with states?)");
  std::vector<PhaseRun> runs;
  // Episode return and end of the episode each step belongs to, found per episode.
  int t = 0;
  while (t < n) {
    // One episode (or the part of it in the trace): [t, e).
    int e = t + 1;
    while (e < n && trace.env_index[e] == trace.env_index[t] && trace.episode_step[e] != 0 &&
           trace.ends[e - 1] == static_cast<uint8_t>(rl::StepEnd::kNone)) {
      ++e;
    }
    const uint8_t last_end = trace.ends[e - 1];
    const bool ended = last_end != static_cast<uint8_t>(rl::StepEnd::kNone);
    double ret = 0.0;
    for (int k = t; k < e; ++k) ret += trace.rewards[k];
    const bool success = last_end == static_cast<uint8_t>(rl::StepEnd::kTerminated) &&
                         trace.rewards[e - 1] > 0.0f;
    const size_t first_run = runs.size();
    int b = t;
    while (b < e) {
      int r = b + 1;
      while (r < e && trace.subgoals[r].stage == trace.subgoals[b].stage) ++r;
      PhaseRun run;
      run.begin = b;
      run.end = r;
      run.subgoal = trace.subgoals[b];
      run.tokens = memory::SubgoalTokenSet(run.subgoal);
      run.level = trace.levels[b];
      run.completed = r < e ? trace.subgoals[r].stage > run.subgoal.stage : success;
      run.last_in_episode = r == e;
      runs.push_back(run);
      b = r;
    }
    for (size_t k = first_run; k < runs.size(); ++k) {
      runs[k].episode_ended = ended;
      runs[k].episode_success = success;
      runs[k].episode_return = ret;
    }
    t = e;
  }
  return runs;
}

UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const SimilarityLevels& levels) {
  UtilityResult out;
  out.u.assign(trace.Size(), 0.0f);
  out.follows.resize(runs.size());
  // Candidates by level, and each segment's ζ tokens, once per batch.
  std::map<uint64_t, std::vector<const memory::Segment*>> by_level;
  std::vector<const memory::Segment*> any_level;
  std::map<uint64_t, memory::TokenSet> zeta_tokens;
  for (const memory::Segment& s : graph.Segments()) {
    (s.level ? by_level[*s.level] : any_level).push_back(&s);
    const memory::GoalNode* g = graph.FindGoal(s.zeta);
    zeta_tokens[s.id] = g ? g->tokens : 0;
  }
  std::vector<uint64_t> contributors;
  for (size_t r = 0; r < runs.size(); ++r) {
    const PhaseRun& run = runs[r];
    const auto visit = [&](const memory::Segment* m) {
      const double weight = m->confidence * m->r_hat * GoalAlignment(run.tokens, zeta_tokens[m->id]);
      const int n = std::min<int>(run.Length(), static_cast<int>(m->steps.size()));
      const int agent0 = run.end - n;
      const int node0 = static_cast<int>(m->steps.size()) - n;
      int matched = 0;
      bool contributed = false;
      for (int j = 0; j < n; ++j) {
        const int t = agent0 + j;
        const memory::Step agent{trace.states[t], trace.actions[t]};
        const memory::Step& ref = m->steps[node0 + j];
        const double s = Similarity(agent, ref, levels);
        if (agent.state.x == ref.state.x && agent.state.y == ref.state.y &&
            agent.action == ref.action) {
          ++matched;
        }
        const double u = weight * s;
        if (u > 0.0) {
          contributed = true;
          out.u[t] = std::max(out.u[t], static_cast<float>(u));
        }
      }
      if (contributed) contributors.push_back(m->id);
      out.follows[r].push_back({m->id, n > 0 ? static_cast<double>(matched) / n : 0.0});
    };
    if (const auto it = by_level.find(run.level); it != by_level.end()) {
      for (const memory::Segment* m : it->second) visit(m);
    }
    for (const memory::Segment* m : any_level) visit(m);
  }
  std::sort(contributors.begin(), contributors.end());
  contributors.erase(std::unique(contributors.begin(), contributors.end()), contributors.end());
  out.contributors = std::move(contributors);
  return out;
}

}  // namespace mira::shaping
