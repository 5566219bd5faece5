// GraphToDot on a run-sized graph: segments grouped by subgoal and level in a grid per subgoal
// (not a column of hundreds of nodes), and the --level / --subgoal filters.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <set>

#include "mira/core/error.h"
#include "mira/memory/graph_file.h"

using mira::memory::DotOptions;
using mira::memory::GoalNode;
using mira::memory::Graph;
using mira::memory::GraphToDot;
using mira::memory::Segment;
using mira::memory::Source;

namespace {

// Goal g0 with subgoals k0, k1, k2; on each of 60 levels two segments per subgoal (one offline,
// one the agent's), and three of any level for k0: 363 segments, as a run's graph has hundreds.
Graph RunSizedGraph() {
  Graph g;
  GoalNode goal;
  goal.id = "g0";
  goal.text = "reach the goal";
  goal.final_goal = true;
  goal.subgoals = {"k0", "k1", "k2"};
  g.AddGoal(goal);
  const char* texts[] = {"pick up the key", "open the door", "go to the goal square"};
  for (int k = 0; k < 3; ++k) {
    GoalNode sub;
    sub.id = "k" + std::to_string(k);
    sub.text = texts[k];
    g.AddGoal(sub);
  }
  for (uint64_t level = 0; level < 60; ++level) {
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < 2; ++i) {
        Segment s;
        s.zeta = "k" + std::to_string(k);
        s.level = level;
        s.source = i == 0 ? Source::kOfflineLlm : Source::kAgent;
        s.confidence = i == 0 ? 1.0 : 0.4;
        s.r_hat = 0.5 + 0.1 * i;
        s.steps.resize(3 + i);
        g.Insert(s);
      }
    }
  }
  for (int i = 0; i < 3; ++i) {
    Segment s;
    s.zeta = "k0";
    s.source = Source::kOnlineLlm;
    s.r_hat = 0.9;
    s.steps.resize(2);
    g.Insert(s);
  }
  return g;
}

size_t Count(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
  return n;
}

// The invisible edges "a" -> "b" of a DOT text, one a line (std::regex trips GCC 12's warnings).
std::vector<std::pair<std::string, std::string>> InvisibleEdges(const std::string& dot) {
  std::vector<std::pair<std::string, std::string>> out;
  const std::string arrow = "\" -> \"", tail = "\" [style=invis];";
  size_t begin = 0;
  while (begin < dot.size()) {
    size_t end = dot.find('\n', begin);
    if (end == std::string::npos) end = dot.size();
    const std::string line = dot.substr(begin, end - begin);
    begin = end + 1;
    const size_t open = line.find('"'), mid = line.find(arrow);
    if (open == std::string::npos || mid == std::string::npos || line.size() < tail.size() ||
        line.compare(line.size() - tail.size(), tail.size(), tail) != 0) {
      continue;
    }
    const size_t to = mid + arrow.size();
    out.emplace_back(line.substr(open + 1, mid - open - 1),
                     line.substr(to, line.size() - tail.size() - to));
  }
  return out;
}

}  // namespace

TEST_CASE("graph dot draws hundreds of segments as one node per subgoal and level",
          "[memory][dot]") {
  const std::string dot = GraphToDot(RunSizedGraph());
  // No node per segment: one per (subgoal, level), 60 levels each and k0's "any level".
  CHECK(Count(dot, "shape=ellipse") == 0);
  CHECK(Count(dot, "[shape=box, style=rounded") == 3 * 60 + 1);
  CHECK_THAT(dot, Catch::Contains("\"k1@5\" [shape=box, style=rounded, label=\"level 5: 2 "
                                  "segment(s)\\nagent 1, offline_llm 1\\nc 0.40-1.00  r "
                                  "0.50-0.60  len 3-4\"]"));
  CHECK_THAT(dot, Catch::Contains("label=\"level any: 3 segment(s)\\nonline_llm 3\\n"));
  CHECK_THAT(dot, Catch::Contains("label=\"k0: 123 segment(s) on 60 level(s) and any level\""));
  CHECK_THAT(dot, Catch::Contains("\"k1\" -> \"k1@0\" [lhead=\"cluster_k1\"]"));
}

TEST_CASE("graph dot lays each subgoal's groups out as a near-square grid", "[memory][dot]") {
  const std::string dot = GraphToDot(RunSizedGraph());
  const auto edges = InvisibleEdges(dot);
  for (const std::string zeta : {"k0", "k1", "k2"}) {
    INFO(zeta);
    // Ranks run left to right: a group pushed right by another group is in a later column; the
    // rest form the first column, each held beside the subgoal by an edge from it.
    std::set<std::string> groups, pushed, held;
    for (const auto& [from, to] : edges) {
      if (to.rfind(zeta + "@", 0) != 0) continue;
      if (from == zeta) held.insert(to);
      if (from.rfind(zeta + "@", 0) == 0) pushed.insert(to), groups.insert(from);
      groups.insert(to);
    }
    const size_t n = zeta == "k0" ? 61 : 60;
    REQUIRE(groups.size() == n);
    const size_t rows = static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(n))));
    CHECK(groups.size() - pushed.size() == rows);  // the first column's height
    CHECK(held.size() == rows - 1);                // and the lhead edge to the first of them
    // Following the pushes, no chain is longer than the number of columns.
    std::map<std::string, std::string> next;
    for (const auto& [from, to] : edges) {
      if (from.rfind(zeta + "@", 0) == 0) next[from] = to;
    }
    size_t longest = 0;
    for (const std::string& start : groups) {
      size_t length = 1;
      for (auto it = next.find(start); it != next.end(); it = next.find(it->second)) ++length;
      longest = std::max(longest, length);
    }
    CHECK(longest == (n + rows - 1) / rows);
  }
}

TEST_CASE("graph dot filters segments by level and by subgoal", "[memory][dot]") {
  const Graph g = RunSizedGraph();
  DotOptions level;
  level.level = 5;
  const std::string five = GraphToDot(g, level);
  // Level 5's six segments and the three of any level, few enough to draw one by one.
  CHECK(Count(five, "shape=ellipse") == 9);
  CHECK(Count(five, "\\nlevel 5 | ") == 6);
  CHECK(Count(five, "\\nlevel any | ") == 3);

  DotOptions sub;
  sub.subgoal = "k1";
  const std::string k1 = GraphToDot(g, sub);
  CHECK(Count(k1, "[shape=box, style=rounded") == 60);
  CHECK(Count(k1, "\"k0@") == 0);
  CHECK(Count(k1, "\"k2@") == 0);
  sub.subgoal = "open the door";  // its text names it too
  CHECK(GraphToDot(g, sub) == k1);

  DotOptions both = level;
  both.subgoal = "k2";
  const std::string k2 = GraphToDot(g, both);
  CHECK(Count(k2, "shape=ellipse") == 2);
  CHECK(Count(k2, " -> \"s") == 2);
  CHECK_THAT(k2, Catch::Contains("\"k2\" -> \"s"));
}

TEST_CASE("graph dot names a subgoal or level the graph does not have", "[memory][dot]") {
  const Graph g = RunSizedGraph();
  DotOptions sub;
  sub.subgoal = "k9";
  CHECK_THROWS_WITH(GraphToDot(g, sub),
                    Catch::Contains("no goal or subgoal 'k9' in the graph (it has g0 \"reach the "
                                    "goal\", k0 \"pick up the key\""));
  CHECK_THROWS_AS(GraphToDot(g, sub), mira::core::UsageError);
  DotOptions level;
  level.level = 999;
  CHECK_THROWS_WITH(GraphToDot(g, level),
                    "no segment of level 999 in the graph (levels with segments: 0, 1, 2, 3, 4, "
                    "5, 6, 7, 8, 9, ...)");
}
