#include "mira/memory/graph.h"

#include <fmt/format.h>

#include <algorithm>

#include "mira/core/check.h"

namespace mira::memory {

const char* SourceName(Source s) {
  switch (s) {
    case Source::kOfflineLlm: return "offline_llm";
    case Source::kOnlineLlm: return "online_llm";
    case Source::kAgent: return "agent";
  }
  return "agent";
}

std::optional<Source> ParseSource(const std::string& name) {
  for (Source s : {Source::kOfflineLlm, Source::kOnlineLlm, Source::kAgent}) {
    if (name == SourceName(s)) return s;
  }
  return std::nullopt;
}

const char* FrameName(Frame f) { return f == Frame::kTarget ? "target" : "level"; }

std::optional<Frame> ParseFrame(const std::string& name) {
  for (Frame f : {Frame::kLevel, Frame::kTarget}) {
    if (name == FrameName(f)) return f;
  }
  return std::nullopt;
}

void Graph::AddGoal(GoalNode node) {
  for (GoalNode& g : goals_) {
    if (g.id == node.id) {
      g = std::move(node);
      return;
    }
  }
  goals_.push_back(std::move(node));
}

const GoalNode* Graph::FindGoal(const std::string& id) const {
  for (const GoalNode& g : goals_) {
    if (g.id == id) return &g;
  }
  return nullptr;
}

const GoalNode* Graph::FindGoalByTokens(TokenSet tokens) const {
  for (const GoalNode& g : goals_) {
    if (g.tokens == tokens) return &g;
  }
  return nullptr;
}

std::string Graph::EnsureSubgoal(const std::string& text) {
  return EnsureSubgoalNode(text, ParseSubgoalTokens(text));
}

std::string Graph::EnsureSubgoal(const env::Subgoal& subgoal) {
  return EnsureSubgoalNode(env::SubgoalText(subgoal), SubgoalTokenSet(subgoal));
}

std::string Graph::EnsureSubgoalNode(const std::string& text, TokenSet tokens) {
  if (const GoalNode* g = FindGoalByTokens(tokens)) return g->id;
  int n = 0;
  while (FindGoal(fmt::format("k{}", n))) ++n;
  GoalNode node;
  node.id = fmt::format("k{}", n);
  node.text = text;
  node.tokens = tokens;
  goals_.push_back(node);
  return node.id;
}

bool Graph::IsFinalGoal(const std::string& zeta) const {
  const GoalNode* g = FindGoal(zeta);
  return g != nullptr && g->final_goal;
}

const Segment* Graph::FindSegment(uint64_t id) const {
  const auto it = std::lower_bound(segments_.begin(), segments_.end(), id,
                                   [](const Segment& s, uint64_t v) { return s.id < v; });
  return it != segments_.end() && it->id == id ? &*it : nullptr;
}

void Graph::Insert(Segment s) {
  MIRA_CHECK(!s.steps.empty(), "a segment needs at least one step");
  if (s.id == 0) s.id = next_id_;
  MIRA_CHECK(FindSegment(s.id) == nullptr, "segment id already in the graph");
  next_id_ = std::max(next_id_, s.id + 1);
  const auto it = std::lower_bound(segments_.begin(), segments_.end(), s.id,
                                   [](const Segment& a, uint64_t v) { return a.id < v; });
  segments_.insert(it, std::move(s));
}

const Segment* Graph::Best(std::optional<uint64_t> level, const std::string& zeta) const {
  const Segment* best = nullptr;
  for (const Segment& s : segments_) {
    if (s.level != level || s.zeta != zeta) continue;
    if (best == nullptr || s.r_hat > best->r_hat) best = &s;
  }
  return best;
}

OfferResult Graph::Offer(Segment candidate, bool revalidates, const MaintenanceOptions& options) {
  const Segment* best = Best(candidate.level, candidate.zeta);
  if (best == nullptr) {
    // No segment for this (level, subgoal): a new node.
    AddNode(std::move(candidate));
    return OfferResult::kAdded;
  }
  Segment& m = segments_[static_cast<size_t>(best - segments_.data())];
  OfferResult result = OfferResult::kKept;
  if (candidate.r_hat > m.r_hat) {
    // A better segment for the same (sub)goal takes the node over, with its own confidence.
    m.steps = std::move(candidate.steps);
    m.r_hat = candidate.r_hat;
    m.confidence = candidate.confidence;
    m.source = candidate.source;
    m.created = ClockFor(m);  // new content: its inactivity window starts again
    ++counters_.replaced;
    result = OfferResult::kReplaced;
  }
  if (candidate.source == Source::kAgent && revalidates) {
    // The agent followed the node successfully: implicit validation.
    m.confidence = std::min(1.0, m.confidence + options.delta_c);
    ++counters_.validated;
    if (result == OfferResult::kKept) result = OfferResult::kValidated;
  }
  return result;
}

void Graph::AddNode(Segment s) {
  s.id = 0;
  s.accesses = 0;
  s.last_access = -1;
  s.created = ClockFor(s);
  Insert(std::move(s));
  ++counters_.added;
}

void Graph::Touch(uint64_t id) {
  const Segment* s = FindSegment(id);
  MIRA_CHECK(s != nullptr, "Touch: no such segment");
  Segment& m = segments_[static_cast<size_t>(s - segments_.data())];
  ++m.accesses;
  m.last_access = ClockFor(m);
}

void Graph::CountEpisode(uint64_t level, int stage_reached) {
  ++episode_clock_;
  ++level_clocks_[level];
  for (int k = 0; k <= stage_reached; ++k) ++stage_clocks_[k];
}

int64_t Graph::StageClock(int stage) const {
  const auto it = stage_clocks_.find(stage);
  return it == stage_clocks_.end() ? 0 : it->second;
}

int64_t Graph::LevelClock(uint64_t level) const {
  const auto it = level_clocks_.find(level);
  return it == level_clocks_.end() ? 0 : it->second;
}

int64_t Graph::ClockFor(const Segment& s) const {
  if (s.frame == Frame::kTarget) {
    return target_clock_ == TargetClock::kStage ? StageClock(s.anchor) : episode_clock_;
  }
  return s.level ? LevelClock(*s.level) : episode_clock_;
}

void Graph::SetClocks(int64_t episode_clock, std::map<uint64_t, int64_t> level_clocks,
                      std::map<int, int64_t> stage_clocks) {
  episode_clock_ = episode_clock;
  level_clocks_ = std::move(level_clocks);
  stage_clocks_ = std::move(stage_clocks);
}

int64_t Graph::Prune(const MaintenanceOptions& options) {
  const size_t before = segments_.size();
  if (options.prune_window > 0) {
    std::erase_if(segments_, [&](const Segment& s) {
      if (IsFinalGoal(s.zeta)) return false;  // kept: needed late, once the agent gets there
      const int64_t since = std::max(s.created, s.last_access);
      return ClockFor(s) - since >= options.prune_window;
    });
  }
  if (options.max_nodes > 0 && static_cast<int64_t>(segments_.size()) > options.max_nodes) {
    // Evict by ascending (final goal, c·r̂, id): the least useful non-goal segments first.
    std::vector<size_t> order(segments_.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    const auto key = [&](size_t i) {
      const Segment& s = segments_[i];
      return std::make_tuple(IsFinalGoal(s.zeta), s.confidence * s.r_hat, s.id);
    };
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
    std::vector<char> drop(segments_.size(), 0);
    const size_t excess = segments_.size() - static_cast<size_t>(options.max_nodes);
    for (size_t k = 0; k < excess; ++k) drop[order[k]] = 1;
    size_t w = 0;
    for (size_t i = 0; i < segments_.size(); ++i) {
      if (drop[i]) continue;
      if (w != i) segments_[w] = std::move(segments_[i]);
      ++w;
    }
    segments_.resize(w);
  }
  const int64_t gone = static_cast<int64_t>(before - segments_.size());
  counters_.pruned += gone;
  return gone;
}

std::vector<const Segment*> Graph::ForLevel(uint64_t level) const {
  std::vector<const Segment*> out;
  for (const Segment& s : segments_) {
    if (s.frame == Frame::kLevel && s.level == level) out.push_back(&s);
  }
  for (const Segment& s : segments_) {
    if (s.frame == Frame::kLevel && !s.level) out.push_back(&s);
  }
  return out;
}

}  // namespace mira::memory
