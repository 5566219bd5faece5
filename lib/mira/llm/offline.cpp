#include "mira/llm/offline.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "mira/env/minigrid.h"
#include "mira/env/subgoal.h"
#include "mira/env/text.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/segments.h"
#include "mira/memory/tokens.h"

namespace mira::llm {
namespace {

// The final goal node of `graph`, made from the env's plan when there is none.
std::string FinalGoal(memory::Graph& graph, const env::Env& e) {
  for (const memory::GoalNode& g : graph.Goals()) {
    if (g.final_goal) return g.id;
  }
  memory::GoalNode g;
  g.id = "g0";
  g.final_goal = true;
  g.text = env::SubgoalText(env::FinalSubgoal(e));
  g.tokens = memory::SubgoalTokenSet(env::FinalSubgoal(e));
  graph.AddGoal(g);
  return g.id;
}

// True when `action` changed nothing it was meant to (a blocked move, an empty pickup, ...); an
// env that is no MiniGrid world (FrozenLake) has only moves.
bool Impossible(int action, const env::SymbolicState& before, const env::SymbolicState& after,
                bool grid_world) {
  if (!grid_world) return before.x == after.x && before.y == after.y;
  switch (action) {
    case env::kForward: return before.x == after.x && before.y == after.y;
    case env::kPickup:
    case env::kDrop: return before.carrying_type == after.carrying_type;
    case env::kToggle: return before.door_states == after.door_states;
    case env::kDone: return true;
    default: return false;  // turns always turn
  }
}

}  // namespace

std::vector<memory::Step> ReplaySuggestion(const env::EnvParams& params, uint64_t level,
                                           env::SymbolicState start, bool doors_given,
                                           const std::vector<int>& actions, int* cut) {
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  e->Reset(level);
  const bool grid_world = env::DescribeEnv(params.name).grid_world;
  if (!doors_given) {
    // The level's own doors; one the segment starts in must be open.
    const env::SymbolicState level_start = e->Symbolic();
    start.num_doors = level_start.num_doors;
    start.door_states = level_start.door_states;
    if (const int k = e->DoorAt(start.x, start.y); k >= 0 && k < env::kMaxSymbolicDoors) {
      start.door_states[k] = env::kOpen;
    }
  }
  std::vector<memory::Step> steps;
  if (const std::string err = e->PlaceAgent(start); !err.empty()) {
    spdlog::debug("suggested segment on level {} dropped: {}", level, err);
    return steps;
  }
  for (size_t k = 0; k < actions.size(); ++k) {
    const env::SymbolicState before = e->Symbolic();
    const int action = actions[k];
    const std::unique_ptr<env::Env> probe = e->Clone();
    const env::StepResult r = probe->Step(action);
    const bool died = r.terminated && r.reward <= 0.0;
    if (died || Impossible(action, before, probe->Symbolic(), grid_world)) {
      *cut += static_cast<int>(actions.size() - k);
      break;
    }
    steps.push_back({before, action});
    e->Step(action);
    if (e->Done()) {
      *cut += static_cast<int>(actions.size() - k - 1);
      break;
    }
  }
  // Steps carry the start's inventory and doors, as the graph file format does (PrepareGraph
  // replays from them).
  for (memory::Step& st : steps) {
    st.state.num_doors = start.num_doors;
    st.state.door_states = start.door_states;
    st.state.carrying_type = start.carrying_type;
    st.state.carrying_colour = start.carrying_colour;
  }
  return steps;
}

void AddAnswerToGraph(const OfflineAnswer& answer, const env::EnvParams& params, uint64_t level,
                      double confidence, memory::Graph& graph, OfflineReport& report) {
  const auto e = env::MakeEnv(env::DeterministicParams(params));
  e->Reset(level);
  const std::string final_goal = FinalGoal(graph, *e);
  // The plan's subgoals join the final goal's ordered list.
  memory::GoalNode goal = *graph.FindGoal(final_goal);
  for (const std::string& text : answer.subgoals) {
    const std::string id = graph.EnsureSubgoal(text);
    if (id != final_goal &&
        std::find(goal.subgoals.begin(), goal.subgoals.end(), id) == goal.subgoals.end()) {
      goal.subgoals.push_back(id);
    }
  }
  graph.AddGoal(goal);
  for (const AnswerSegment& seg : answer.segments) {
    int cut = 0;
    std::vector<memory::Step> steps =
        ReplaySuggestion(params, level, seg.start, seg.doors_given, seg.actions, &cut);
    report.steps_cut += cut;
    if (steps.empty()) {
      ++report.segments_dropped;
      continue;
    }
    memory::Segment s;
    s.level = level;
    s.source = memory::Source::kOfflineLlm;
    s.confidence = confidence;
    s.r_hat = memory::kRHatUnknown;
    s.zeta = graph.EnsureSubgoal(seg.subgoal);
    s.steps = std::move(steps);
    graph.Insert(std::move(s));
    ++report.segments;
  }
}

std::optional<OfflineReply> AskOffline(const env::Env& env, uint64_t level,
                                       const PromptTemplate& prompt, Client& client) {
  const std::string env_name = env.Params().name;
  const std::string text = Render(prompt, {{"level", env::DescribeLevel(env)}});
  const Screened answer =
      client.Ask(text, prompt.hash, false, [&](const std::string& t, std::string* why) {
        const auto a = ParseOfflineAnswer(t, env_name, why);
        return a ? std::optional<std::string>(Canonical(*a)) : std::nullopt;
      });
  if (!answer.accepted) {
    spdlog::info("offline query for level {}: screened out ({})", level, answer.reason);
    return std::nullopt;
  }
  auto parsed = ParseOfflineAnswer(answer.text, env_name, nullptr);
  if (!parsed) return std::nullopt;  // cannot happen: screening parsed it
  return OfflineReply{std::move(*parsed), std::clamp(answer.confidence, 0.0, 1.0)};
}

memory::Graph BuildOfflinePrior(const env::EnvParams& params, const std::vector<uint64_t>& levels,
                                const PromptTemplate& prompt, Client& client,
                                OfflineReport* report) {
  OfflineReport local;
  OfflineReport& rep = report ? *report : local;
  memory::Graph graph;
  const auto e = env::MakeEnv(params);
  for (uint64_t level : levels) {
    e->Reset(level);
    ++rep.queries;
    const std::optional<OfflineReply> reply = AskOffline(*e, level, prompt, client);
    if (!reply) continue;
    ++rep.accepted;
    AddAnswerToGraph(reply->answer, params, level, reply->confidence, graph, rep);
  }
  if (graph.Goals().empty()) {
    e->Reset(levels.empty() ? 0 : levels.front());
    FinalGoal(graph, *e);
  }
  memory::PrepareGraph(graph, params, "offline prior");
  return graph;
}

}  // namespace mira::llm
