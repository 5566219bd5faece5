#include "mira/shaping/utility.h"

#include <algorithm>
#include <map>
#include <unordered_map>

#include "mira/core/check.h"
#include "mira/rl/gae.h"

namespace mira::shaping {

double Similarity(const memory::Step& agent, const memory::Step& node, const SimilarityLevels& l) {
  const bool same_cell = agent.state.x == node.state.x && agent.state.y == node.state.y;
  const bool same_action = agent.action == node.action;
  if (!l.use_direction) return same_cell && same_action ? l.high : 0.0;
  if (same_cell && same_action) return agent.state.dir == node.state.dir ? l.high : l.mid;
  const int turn = (agent.state.dir - node.state.dir + 4) & 3;
  if (turn == 1 || turn == 3) return l.low;  // d_a ± 1 mod 4 = d_m: one turn apart
  return 0.0;
}

std::vector<PhaseRun> PhaseRuns(const AgentTrace& trace) {
  const int n = trace.Size();
  MIRA_CHECK(
      static_cast<int>(trace.states.size()) == n && static_cast<int>(trace.subgoals.size()) == n &&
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
    const bool success =
        last_end == static_cast<uint8_t>(rl::StepEnd::kTerminated) && trace.rewards[e - 1] > 0.0f;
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

std::vector<EpisodeStages::Ended> EpisodeStages::Add(const AgentTrace& trace,
                                                     std::span<const PhaseRun> runs) {
  std::vector<Ended> ended;
  for (const PhaseRun& run : runs) {
    const int env = trace.env_index[run.begin];
    MIRA_CHECK(env >= 0 && static_cast<size_t>(env) < reached_.size(),
               "EpisodeStages: an env index beyond the envs it was made for");
    int& reached = reached_[static_cast<size_t>(env)];
    if (trace.episode_step[run.begin] == 0) reached = -1;  // a new episode
    reached = std::max(reached, run.subgoal.stage);
    if (run.last_in_episode && run.episode_ended) {
      ended.push_back({run.level, reached});
      reached = -1;
    }
  }
  return ended;
}

const char* AlignmentName(Alignment a) { return a == Alignment::kTail ? "tail" : "unfold"; }

namespace {

// A segment step's cell under one scope: a level's cells, any level's, or a plan stage's
// target frame.
struct CellKey {
  uint8_t kind = 0;    // 0 level, 1 any level, 2 target frame
  uint64_t scope = 0;  // the level seed, or the anchor stage
  int x = 0, y = 0;
  bool operator==(const CellKey&) const = default;
};
struct CellKeyHash {
  size_t operator()(const CellKey& k) const {
    uint64_t h = k.scope * 0x9E3779B97F4A7C15ull;
    h ^= (static_cast<uint64_t>(k.kind) << 40) ^ (static_cast<uint64_t>(k.x + 1024) << 20) ^
         static_cast<uint64_t>(k.y + 1024);
    h *= 0xBF58476D1CE4E5B9ull;
    return static_cast<size_t>(h ^ (h >> 31));
  }
};
CellKey KeyOf(const memory::Segment& m, const memory::Step& st) {
  if (m.frame == memory::Frame::kTarget) {
    return {2, static_cast<uint64_t>(m.anchor), st.state.x, st.state.y};
  }
  return m.level ? CellKey{0, *m.level, st.state.x, st.state.y}
                 : CellKey{1, 0, st.state.x, st.state.y};
}

struct Entry {
  const memory::Segment* m = nullptr;
  int index = 0;  // position of m in the graph's segment list
  int j = 0;      // the step of m at this cell
};

bool HasTarget(const env::Subgoal& s) { return s.target.x >= 0 && s.target.y >= 0; }

// The agent step in a segment's frame.
memory::Step InFrame(const memory::Step& agent, const memory::Segment& m, const env::Subgoal& sub) {
  memory::Step out = agent;
  if (m.frame == memory::Frame::kTarget) {
    out.state.x -= sub.target.x;
    out.state.y -= sub.target.y;
  }
  return out;
}

bool SameCellAndAction(const memory::Step& a, const memory::Step& b) {
  return a.state.x == b.state.x && a.state.y == b.state.y && a.action == b.action;
}

}  // namespace

UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const SimilarityLevels& levels) {
  UtilityOptions o;
  o.similarity = levels;
  o.alignment = Alignment::kTail;
  o.colour_tokens = true;
  return ComputeUtility(graph, trace, runs, o);
}

UtilityResult ComputeUtility(const memory::Graph& graph, const AgentTrace& trace,
                             std::span<const PhaseRun> runs, const UtilityOptions& options) {
  UtilityResult out;
  out.u.assign(trace.Size(), 0.0f);
  out.follows.resize(runs.size());
  const memory::TokenSet mask =
      options.colour_tokens ? ~memory::TokenSet{0} : ~memory::ColourTokenMask();
  const auto& segments = graph.Segments();
  // Each segment's ζ tokens, once per batch.
  std::vector<memory::TokenSet> zeta_tokens(segments.size(), 0);
  for (size_t i = 0; i < segments.size(); ++i) {
    const memory::GoalNode* g = graph.FindGoal(segments[i].zeta);
    zeta_tokens[i] = g ? (g->tokens & mask) : 0;
  }
  std::vector<char> contributed(segments.size(), 0);
  const auto weight = [&](int index, const PhaseRun& run) {
    const memory::Segment& m = segments[static_cast<size_t>(index)];
    return m.confidence * m.r_hat * GoalAlignment(run.tokens & mask, zeta_tokens[index]);
  };

  if (options.alignment == Alignment::kTail) {
    // Candidates by scope, once per batch.
    std::map<uint64_t, std::vector<int>> by_level, by_stage;
    std::vector<int> any_level;
    for (size_t i = 0; i < segments.size(); ++i) {
      const memory::Segment& s = segments[i];
      if (s.frame == memory::Frame::kTarget) {
        by_stage[static_cast<uint64_t>(s.anchor)].push_back(static_cast<int>(i));
      } else {
        (s.level ? by_level[*s.level] : any_level).push_back(static_cast<int>(i));
      }
    }
    for (size_t r = 0; r < runs.size(); ++r) {
      const PhaseRun& run = runs[r];
      const auto visit = [&](int index) {
        const memory::Segment& m = segments[static_cast<size_t>(index)];
        const double w = weight(index, run);
        const int n = std::min<int>(run.Length(), static_cast<int>(m.steps.size()));
        const int agent0 = run.end - n;
        const int node0 = static_cast<int>(m.steps.size()) - n;
        int matched = 0;
        for (int j = 0; j < n; ++j) {
          const int t = agent0 + j;
          const memory::Step agent =
              InFrame({trace.states[t], trace.actions[t]}, m, trace.subgoals[t]);
          const memory::Step& ref = m.steps[node0 + j];
          if (SameCellAndAction(agent, ref)) ++matched;
          const double u = w * Similarity(agent, ref, options.similarity);
          if (u > 0.0) {
            contributed[static_cast<size_t>(index)] = 1;
            out.u[t] = std::max(out.u[t], static_cast<float>(u));
          }
        }
        out.follows[r].push_back({m.id, n > 0 ? static_cast<double>(matched) / n : 0.0});
      };
      if (const auto it = by_level.find(run.level); it != by_level.end()) {
        for (int i : it->second) visit(i);
      }
      for (int i : any_level) visit(i);
      if (HasTarget(run.subgoal)) {
        if (const auto it = by_stage.find(static_cast<uint64_t>(run.subgoal.stage));
            it != by_stage.end()) {
          for (int i : it->second) visit(i);
        }
      }
    }
  } else {
    // Every stored step by its cell, once per batch.
    std::unordered_map<CellKey, std::vector<Entry>, CellKeyHash> cells;
    for (size_t i = 0; i < segments.size(); ++i) {
      const memory::Segment& m = segments[i];
      for (size_t j = 0; j < m.steps.size(); ++j) {
        cells[KeyOf(m, m.steps[j])].push_back({&m, static_cast<int>(i), static_cast<int>(j)});
      }
    }
    // Per run and segment met: the last segment step paired so far, and how many pairs shared
    // the segment's cell and action.
    struct Met {
      int index = 0;
      int last_j = -1;
      int matched = 0;
    };
    std::vector<Met> met;
    for (size_t r = 0; r < runs.size(); ++r) {
      const PhaseRun& run = runs[r];
      met.clear();
      const auto state_of = [&](int index) -> Met& {
        for (Met& x : met) {
          if (x.index == index) return x;
        }
        met.push_back({index, -1, 0});
        return met.back();
      };
      const auto pair = [&](int t, const CellKey& key) {
        const auto it = cells.find(key);
        if (it == cells.end()) return;
        const memory::Step agent{trace.states[t], trace.actions[t]};
        int paired = -1;  // the segment this step was just paired with (its entries are adjacent)
        for (const Entry& e : it->second) {
          if (e.index == paired) continue;
          Met& m = state_of(e.index);
          // The alignment only moves forward along the segment: a step the run has already been
          // paired with (or one before it) is not paired again, so going round in circles on
          // stored cells earns nothing more.
          if (e.j <= m.last_j) continue;
          paired = e.index;
          m.last_j = e.j;
          const memory::Step in_frame = InFrame(agent, *e.m, trace.subgoals[t]);
          const memory::Step& ref = e.m->steps[static_cast<size_t>(e.j)];
          m.matched += SameCellAndAction(in_frame, ref) ? 1 : 0;
          const double u = weight(e.index, run) * Similarity(in_frame, ref, options.similarity);
          if (u > 0.0) {
            contributed[static_cast<size_t>(e.index)] = 1;
            out.u[t] = std::max(out.u[t], static_cast<float>(u));
          }
        }
      };
      for (int t = run.begin; t < run.end; ++t) {
        const env::SymbolicState& st = trace.states[t];
        pair(t, {0, run.level, st.x, st.y});
        pair(t, {1, 0, st.x, st.y});
        const env::Subgoal& sub = trace.subgoals[t];
        if (HasTarget(sub)) {
          pair(t, {2, static_cast<uint64_t>(sub.stage), st.x - sub.target.x, st.y - sub.target.y});
        }
      }
      std::sort(met.begin(), met.end(),
                [](const Met& a, const Met& b) { return a.index < b.index; });
      for (const Met& x : met) {
        const memory::Segment& m = segments[static_cast<size_t>(x.index)];
        const int n = std::min<int>(run.Length(), static_cast<int>(m.steps.size()));
        const double fraction = n > 0 ? static_cast<double>(x.matched) / n : 0.0;
        out.follows[r].push_back({m.id, fraction});
      }
    }
  }
  for (size_t i = 0; i < segments.size(); ++i) {
    if (contributed[i]) out.contributors.push_back(segments[i].id);
  }
  return out;
}

}  // namespace mira::shaping
