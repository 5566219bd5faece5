#include "mira/llm/teacher.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <thread>

#include "mira/core/hash.h"
#include "mira/core/rng.h"
#include "mira/env/planner.h"
#include "mira/env/subgoal.h"

namespace mira::llm {
namespace {

using nlohmann::json;

constexpr const char* kDirWord[4] = {"east", "south", "west", "north"};

int ColourCode(const std::string& word) {
  for (int c = 0; c < env::kNumColours; ++c) {
    if (word == env::ColourName(c)) return c;
  }
  return -1;
}

// The text after `label` up to the end of its line (without a final '.'), or "".
std::string LineAfter(const std::string& text, const std::string& label) {
  const size_t at = text.find(label);
  if (at == std::string::npos) return "";
  const size_t begin = at + label.size();
  size_t end = text.find('\n', begin);
  if (end == std::string::npos) end = text.size();
  std::string line = text.substr(begin, end - begin);
  while (!line.empty() && (line.back() == '.' || line.back() == ' ' || line.back() == '\r')) {
    line.pop_back();
  }
  return line;
}

std::vector<std::string> Split(const std::string& s, const std::string& sep) {
  std::vector<std::string> out;
  size_t from = 0;
  while (from <= s.size()) {
    const size_t at = s.find(sep, from);
    out.push_back(s.substr(from, at == std::string::npos ? std::string::npos : at - from));
    if (at == std::string::npos) break;
    from = at + sep.size();
  }
  return out;
}

// Cells of "column 3, rows 1-6; row 4, columns 1-3; (5, 2)".
bool ParseRuns(const std::string& text, std::vector<env::Pos>& cells) {
  if (text.empty()) return true;
  for (const std::string& part : Split(text, "; ")) {
    int a = 0, b = 0, c = 0;
    if (std::sscanf(part.c_str(), "column %d, rows %d-%d", &a, &b, &c) == 3) {
      for (int y = b; y <= c; ++y) cells.push_back({a, y});
    } else if (std::sscanf(part.c_str(), "row %d, columns %d-%d", &a, &b, &c) == 3) {
      for (int x = b; x <= c; ++x) cells.push_back({x, a});
    } else if (std::sscanf(part.c_str(), "(%d, %d)", &a, &b) == 2) {
      cells.push_back({a, b});
    } else {
      return false;
    }
  }
  return true;
}

// "a locked yellow door" / "the green goal" / "a red ball" -> cell.
std::optional<env::Cell> ParseObject(const std::string& phrase) {
  std::vector<std::string> w = Split(phrase, " ");
  if (!w.empty() && (w[0] == "a" || w[0] == "an" || w[0] == "the")) w.erase(w.begin());
  if (w.size() == 2 && w[1] == "goal") return env::Cell{env::kGoal, env::kGreen, 0, 0};
  if (w.size() == 3 && w[1] == "floor") {
    const int c = ColourCode(w[0]);
    if (c < 0) return std::nullopt;
    return env::Cell{env::kFloor, static_cast<uint8_t>(c), 0, 0};
  }
  if (w.size() == 3 && w[2] == "door") {
    const int c = ColourCode(w[1]);
    const int state = w[0] == "open"     ? env::kOpen
                      : w[0] == "closed" ? env::kClosed
                      : w[0] == "locked" ? env::kLocked
                                         : -1;
    if (c < 0 || state < 0) return std::nullopt;
    return env::Cell{env::kDoor, static_cast<uint8_t>(c), static_cast<uint8_t>(state), 0};
  }
  if (w.size() == 2) {
    const int c = ColourCode(w[0]);
    if (c < 0) return std::nullopt;
    for (int t = env::kKey; t <= env::kBox; ++t) {
      if (w[1] == env::TypeName(t)) {
        return env::Cell{static_cast<uint8_t>(t), static_cast<uint8_t>(c), 0, 0};
      }
    }
  }
  return std::nullopt;
}

std::optional<ParsedLevel> Fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return std::nullopt;
}

// Appends text to an answer with one synthetic probability per token (runs of letters and
// digits, or single other characters), so screening sees a realistic token stream.
class AnswerWriter {
 public:
  explicit AnswerWriter(core::Rng& rng) : rng_(rng) {}
  // `p` is the probability the teacher gives the words of `s` (punctuation gets 0.999).
  void Add(const std::string& s, double p) {
    size_t i = 0;
    while (i < s.size()) {
      size_t j = i + 1;
      const auto word = [&](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
      };
      if (word(s[i])) {
        while (j < s.size() && word(s[j])) ++j;
      }
      const std::string token = s.substr(i, j - i);
      double q = word(s[i]) ? p * (0.97 + 0.03 * rng_.UniformDouble()) : 0.999;
      tokens.push_back(token);
      logprobs.push_back(std::log(std::clamp(q, 1e-6, 1.0)));
      text += token;
      i = j;
    }
  }
  // Text with confidence marks: after a "~", a part that starts with "!" is one the teacher is
  // unsure of (low probabilities); everything else is written confidently.
  void AddMarked(const std::string& s) {
    for (const std::string& part : Split(s, "~")) {
      const bool unsure = part.rfind("!", 0) == 0;
      Add(unsure ? part.substr(1) : part, unsure ? 0.3 : 0.96);
    }
  }
  std::string text;
  std::vector<std::string> tokens;
  std::vector<double> logprobs;

 private:
  core::Rng& rng_;
};

std::string Quote(const std::string& s) { return json(s).dump(); }

}  // namespace

std::optional<TeacherProfile> MakeTeacherProfile(const std::string& name) {
  TeacherProfile p;
  p.name = name;
  if (name == "accurate_segmented") return p;
  if (name == "full") {
    p.segmented = false;
    return p;
  }
  if (name == "wasteful") {
    p.segmented = false;
    p.wasteful = true;
    return p;
  }
  if (name == "unreliable") {
    p.segmented = false;
    p.wrong_action_rate = 0.2;
    p.hallucination_rate = 0.3;
    return p;
  }
  return std::nullopt;
}

std::string TeacherProfileNames() { return "accurate_segmented, full, wasteful, unreliable"; }

std::optional<ParsedLevel> ParseLevelDescription(const std::string& prompt, std::string* why) {
  ParsedLevel level;
  if (prompt.find("FrozenLake, ") != std::string::npos) {
    level.frozenlake = true;
    const size_t map = prompt.find("Map:\n");
    if (map == std::string::npos) return Fail(why, "no FrozenLake map in the prompt");
    size_t at = map + 5;
    while (at < prompt.size()) {
      const size_t end = prompt.find('\n', at);
      std::string row = prompt.substr(at, end == std::string::npos ? std::string::npos : end - at);
      const size_t first = row.find_first_not_of(' ');
      if (first == std::string::npos) break;
      row = row.substr(first);
      if (row.find_first_not_of("SFHG") != std::string::npos) break;
      level.lake_map.push_back(row);
      if (end == std::string::npos) break;
      at = end + 1;
    }
    if (level.lake_map.empty() || level.lake_map.size() != level.lake_map[0].size()) {
      return Fail(why, "the FrozenLake map is not square");
    }
    int state = 0;
    const std::string agent = LineAfter(prompt, "The agent is at state ");
    if (agent.empty() || std::sscanf(agent.c_str(), "%d", &state) != 1) {
      return Fail(why, "no agent state in the prompt");
    }
    level.lake_state = state;
    return level;
  }
  int w = 0, h = 0;
  const std::string size = LineAfter(prompt, "The grid has ");
  if (size.empty() || std::sscanf(size.c_str(), "%d columns and %d rows", &w, &h) != 2 || w < 3 ||
      h < 3 || w > env::kMaxGridSide || h > env::kMaxGridSide) {
    return Fail(why, "no grid size in the prompt");
  }
  env::MiniGridState& g = level.grid;
  g.width = w;
  g.height = h;
  g.cells.assign(static_cast<size_t>(w) * h, env::kEmptyCell);
  for (int x = 0; x < w; ++x) g.At(x, 0) = g.At(x, h - 1) = env::kGreyWall;
  for (int y = 0; y < h; ++y) g.At(0, y) = g.At(w - 1, y) = env::kGreyWall;
  std::vector<env::Pos> walls, lava;
  if (!ParseRuns(LineAfter(prompt, "Inner walls: "), walls) ||
      !ParseRuns(LineAfter(prompt, "Lava (deadly): "), lava)) {
    return Fail(why, "unreadable wall or lava list");
  }
  const auto inside = [&](env::Pos p) { return p.x >= 0 && p.y >= 0 && p.x < w && p.y < h; };
  for (env::Pos p : walls) {
    if (!inside(p)) return Fail(why, "a wall outside the grid");
    g.At(p.x, p.y) = env::kGreyWall;
  }
  for (env::Pos p : lava) {
    if (!inside(p)) return Fail(why, "lava outside the grid");
    g.At(p.x, p.y) = env::Cell{env::kLava, env::kRed, 0, 0};
  }
  bool balls_or_boxes = false, has_key = false;
  std::vector<env::Pos> red_balls, red_doors, blue_doors;
  const std::string objects = LineAfter(prompt, "Objects: ");
  if (!objects.empty()) {
    for (const std::string& item : Split(objects, "; ")) {
      const size_t at = item.rfind(" at (");
      int x = 0, y = 0;
      if (at == std::string::npos || std::sscanf(item.c_str() + at, " at (%d, %d)", &x, &y) != 2 ||
          !inside({x, y})) {
        return Fail(why, "unreadable object '" + item + "'");
      }
      const auto cell = ParseObject(item.substr(0, at));
      if (!cell) return Fail(why, "unknown object '" + item.substr(0, at) + "'");
      g.At(x, y) = *cell;
      balls_or_boxes |= cell->type == env::kBall || cell->type == env::kBox;
      has_key |= cell->type == env::kKey;
      if (cell->type == env::kBall && cell->colour == env::kRed) red_balls.push_back({x, y});
      if (cell->type == env::kDoor && cell->colour == env::kRed) red_doors.push_back({x, y});
      if (cell->type == env::kDoor && cell->colour == env::kBlue) blue_doors.push_back({x, y});
    }
  }
  int ax = 0, ay = 0;
  char facing[16] = {0};
  const std::string agent = LineAfter(prompt, "The agent is at (");
  if (agent.empty() ||
      std::sscanf(agent.c_str(), "%d, %d), facing %15[a-z]", &ax, &ay, facing) != 3 ||
      !inside({ax, ay})) {
    return Fail(why, "no agent pose in the prompt");
  }
  g.agent_pos = {ax, ay};
  g.agent_dir = -1;
  for (int d = 0; d < 4; ++d) {
    if (std::strcmp(facing, kDirWord[d]) == 0) g.agent_dir = d;
  }
  if (g.agent_dir < 0) return Fail(why, "unknown agent direction");
  const size_t carrying = agent.find("carrying ");
  if (carrying != std::string::npos && agent.substr(carrying + 9) != "nothing") {
    const auto cell = ParseObject(agent.substr(carrying + 9));
    if (cell) g.carrying = *cell;
  }
  g.mission = LineAfter(prompt, "Mission: ");
  const std::string& m = g.mission;
  if (m.find("red door") != std::string::npos && m.find("blue door") != std::string::npos) {
    g.task = env::Task::kRedBlueDoors;
    if (red_doors.size() != 1 || blue_doors.size() != 1) return Fail(why, "RedBlueDoors doors");
    g.red_door_pos = red_doors[0];
    g.blue_door_pos = blue_doors[0];
  } else if (m.find("go to") != std::string::npos && m.find("red ball") != std::string::npos) {
    g.task = env::Task::kGoToRedBall;
    g.goto_targets = red_balls;
  } else if (m.find("lava") != std::string::npos) {
    g.task = env::Task::kLavaCrossing;
  } else if (has_key || g.carrying.type == env::kKey) {
    g.task = balls_or_boxes ? env::Task::kDistractedDoorKey : env::Task::kDoorKey;
  } else {
    return Fail(why, "unknown task for mission '" + m + "'");
  }
  g.max_steps = 100000;
  g.step_count = 0;
  return level;
}

// The version of the teacher's answers, part of its identity and so of every cache key: a
// change to what it answers must not be served from answers cached before it. v2: the
// unreliable profile errs in online answers too; v3: online plans walk to what the last view
// shows (several actions) instead of acting only on what is directly ahead.
constexpr int kTeacherVersion = 3;

std::string SimulatedTeacher::Identity(const ChatRequest&) const {
  return fmt::format("simulated:{}:w{}:h{}:c{}:s{}:v{}", profile_.name, profile_.wrong_action_rate,
                     profile_.hallucination_rate, profile_.confident ? 1 : 0, profile_.seed,
                     kTeacherVersion);
}

std::string SimulatedTeacher::Answer(const std::string& prompt, int sample) const {
  ChatRequest r;
  r.messages.push_back({"user", prompt});
  r.seed = static_cast<uint64_t>(sample);
  ProviderError e;
  SimulatedTeacher copy = *this;
  copy.profile_.latency_ms = 0;
  const auto response = copy.Complete(r, &e);
  return response ? response->choices.front().text : "";
}

std::optional<ChatResponse> SimulatedTeacher::Complete(const ChatRequest& request,
                                                       ProviderError* error) {
  const auto start = std::chrono::steady_clock::now();
  std::string prompt;
  for (const ChatMessage& m : request.messages) {
    if (m.role == "user") prompt = m.content;
  }
  ChatResponse response;
  response.served_model = Identity(request);
  response.prompt_tokens = static_cast<int64_t>(prompt.size() / 4);
  const bool online = prompt.find("\"discourage\"") != std::string::npos;
  const bool next = !online && prompt.find("{\"next\":") != std::string::npos;
  const bool plan = !online && !next && prompt.find("{\"plan\":") != std::string::npos;
  for (int k = 0; k < std::max(1, request.n); ++k) {
    // One stream per (prompt, profile, sample): the same question gets the same answer.
    const uint64_t seed =
        core::HashName(prompt) ^ core::DeriveSeed(profile_.seed, "teacher", request.seed * 64 + k);
    core::Rng rng(seed);
    AnswerWriter out(rng);
    if (online) {
      const std::string answer = OnlineAnswer(prompt, seed);
      if (answer.find('~') != std::string::npos) {
        out.AddMarked(answer);  // a wrong answer the teacher is unsure of
      } else {
        out.Add(answer, 0.95);
      }
    } else if (next) {
      out.AddMarked(NextAnswer(prompt, seed));
    } else {
      std::string why;
      const auto level = ParseLevelDescription(prompt, &why);
      if (!level) {
        // What a model says when it cannot follow: prose, no JSON (fails screening).
        out.Add("I could not read the level from the description (" + why + ").", 0.5);
      } else {
        out.AddMarked(plan ? PlanAnswer(*level, seed) : OfflineAnswer(*level, seed));
      }
    }
    Choice c;
    c.text = out.text;
    if (request.logprobs) {
      c.tokens = out.tokens;
      c.logprobs = out.logprobs;
    }
    c.finish_reason = "stop";
    response.completion_tokens += static_cast<int64_t>(out.tokens.size());
    response.choices.push_back(std::move(c));
  }
  if (profile_.latency_ms > 0) {
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(profile_.latency_ms));
  }
  response.latency_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  (void)error;
  return response;
}

std::string SimulatedTeacher::OfflineAnswer(const ParsedLevel& level, uint64_t seed) const {
  core::Rng rng(seed ^ 0x9e3779b97f4a7c15ULL);
  if (level.frozenlake) {
    // Best path by breadth-first search, and a second-best that avoids the best one's first move.
    const int side = static_cast<int>(level.lake_map.size());
    const auto letter = [&](int s) { return level.lake_map[s / side][s % side]; };
    static constexpr int kDx[4] = {-1, 0, 1, 0}, kDy[4] = {0, 1, 0, -1};
    static constexpr const char* kMove[4] = {"left", "down", "right", "up"};
    const auto bfs = [&](int banned_first) {
      std::vector<int> prev(side * side, -2), how(side * side, -1);
      std::vector<int> queue = {level.lake_state};
      prev[level.lake_state] = -1;
      for (size_t head = 0; head < queue.size(); ++head) {
        const int s = queue[head];
        if (letter(s) == 'G') {
          std::vector<int> moves;
          for (int t = s; prev[t] >= 0; t = prev[t]) moves.insert(moves.begin(), how[t]);
          return moves;
        }
        for (int a = 0; a < 4; ++a) {
          if (s == level.lake_state && a == banned_first) continue;
          const int x = s % side + kDx[a], y = s / side + kDy[a];
          if (x < 0 || y < 0 || x >= side || y >= side) continue;
          const int t = y * side + x;
          if (prev[t] != -2 || letter(t) == 'H') continue;
          prev[t] = s;
          how[t] = a;
          queue.push_back(t);
        }
      }
      return std::vector<int>{};
    };
    std::vector<std::vector<int>> paths;
    const std::vector<int> best = bfs(-1);
    if (!best.empty()) paths.push_back(best);
    if (!best.empty()) {
      const std::vector<int> second = bfs(best.front());
      if (!second.empty()) paths.push_back(second);
    }
    std::string text = "{\"subgoals\": [\"reach the goal\"], \"segments\": [";
    for (size_t i = 0; i < paths.size(); ++i) {
      text += fmt::format(
          "{}{{\"subgoal\": \"reach the goal\", \"start\": {{\"x\": {}, \"y\": {}}}, "
          "\"actions\": [",
          i ? ", " : "", level.lake_state % side, level.lake_state / side);
      for (size_t k = 0; k < paths[i].size(); ++k) {
        text += fmt::format("{}\"{}\"", k ? ", " : "", kMove[paths[i][k]]);
      }
      text += "]}";
    }
    return text + "]}";
  }

  env::MiniGridEnv e(level.grid);
  const std::vector<env::PlannedStep> plan = env::PlayPlan(e, 1000);
  // Subgoals in plan order.
  std::vector<std::string> subgoals;
  for (const auto& s : plan) {
    const std::string t = env::SubgoalText(s.subgoal);
    if (subgoals.empty() || subgoals.back() != t) {
      if (std::find(subgoals.begin(), subgoals.end(), t) == subgoals.end()) subgoals.push_back(t);
    }
  }
  // Segments: [begin, end) ranges of the plan.
  struct Range {
    size_t begin, end;
  };
  std::vector<Range> ranges;
  size_t first_pickup = plan.size();
  for (size_t i = 0; i < plan.size(); ++i) {
    if (plan[i].action == env::kPickup) {
      first_pickup = i;
      break;
    }
  }
  if (profile_.segmented && first_pickup + 1 < plan.size()) {
    size_t toggle = plan.size();
    for (size_t i = first_pickup + 1; i < plan.size(); ++i) {
      if (plan[i].action == env::kToggle) {
        toggle = i;
        break;
      }
    }
    if (toggle + 1 < plan.size()) {
      ranges.push_back({first_pickup + 1, toggle + 1});
      ranges.push_back({toggle + 1, plan.size()});
    } else {
      ranges.push_back({first_pickup + 1, plan.size()});
    }
  } else if (!plan.empty()) {
    ranges.push_back({0, plan.size()});
  }
  std::string text = "{\"subgoals\": [";
  for (size_t i = 0; i < subgoals.size(); ++i) text += (i ? ", " : "") + Quote(subgoals[i]);
  text += "], \"segments\": [";
  for (size_t r = 0; r < ranges.size(); ++r) {
    const auto [b, end] = ranges[r];
    env::SymbolicState start = plan[b].state;
    const std::string subgoal = env::SubgoalText(plan[end - 1].subgoal);
    std::vector<int> actions;
    for (size_t k = b; k < end; ++k) {
      actions.push_back(plan[k].action);
      if (profile_.wasteful && plan[k].action == env::kPickup) {
        // Looks back at the door and returns: four turns that change nothing.
        actions.insert(actions.end(), {env::kLeft, env::kLeft, env::kRight, env::kRight});
      }
    }
    bool corrupted = false;
    if (profile_.hallucination_rate > 0 && rng.UniformDouble() < profile_.hallucination_rate) {
      // One cell off, to either side that stays inside the walls (never the true cell).
      const int step = rng.UniformDouble() < 0.5 ? 1 : -1;
      const int x = start.x + step >= 1 && start.x + step <= level.grid.width - 2 ? start.x + step
                                                                                  : start.x - step;
      start.x = std::clamp(x, 1, level.grid.width - 2);
      corrupted = true;
    }
    for (int& a : actions) {
      if (profile_.wrong_action_rate > 0 && rng.UniformDouble() < profile_.wrong_action_rate) {
        a = (a + 1 + static_cast<int>(rng.UniformInt(0, 2))) % 3;  // another of left/right/forward
        corrupted = true;
      }
    }
    std::string seg =
        fmt::format("{{\"subgoal\": {}, \"start\": {{\"x\": {}, \"y\": {}, \"dir\": \"{}\"}}, ",
                    Quote(subgoal), start.x, start.y, kDirWord[start.dir]);
    seg += "\"carrying\": " +
           Quote(start.carrying_type == 0
                     ? std::string("none")
                     : fmt::format("{} {}", env::ColourName(start.carrying_colour),
                                   env::TypeName(start.carrying_type))) +
           ", ";
    if (start.num_doors > 0) {
      seg += "\"doors\": [";
      for (int d = 0; d < start.num_doors && d < env::kMaxSymbolicDoors; ++d) {
        const int st = start.door_states[d];
        seg += fmt::format("{}\"{}\"", d ? ", " : "",
                           st == env::kOpen     ? "open"
                           : st == env::kClosed ? "closed"
                                                : "locked");
      }
      seg += "], ";
    }
    seg += "\"actions\": [";
    const auto& names = env::ActionNames(e.Params().name);
    for (size_t k = 0; k < actions.size(); ++k)
      seg += fmt::format("{}\"{}\"", k ? ", " : "", names[actions[k]]);
    seg += "]}";
    text += r ? ", " : "";
    // An unsure teacher's corrupted segment gets low token probabilities ("~!" marks it).
    text += corrupted && !profile_.confident ? "~!" + seg + "~" : seg;
  }
  return text + "]}";
}

namespace {

// A short plan read off the last view of an online prompt (env::DescribeView's words), as the
// paper's example answers are ("turn left, move forward, toggle"): the most useful object in
// sight, walked to by the offsets the view gives (forward, then turn towards its side, forward,
// then the object's action). Obstacles on the way are not considered: the replay of the plan
// cuts what cannot be done.
struct ViewPlan {
  std::string subgoal;
  std::vector<std::string> actions;
  bool lava_ahead = false;
};

struct SeenObject {
  std::string phrase;
  int ahead = 0;
  int right = 0;  // negative: to the left
};

std::optional<SeenObject> ParseSeen(const std::string& item) {
  // "<phrase> N step(s) ahead[ and M to the left|right]" or "<phrase> M step(s) to the left|right".
  static const std::regex re(
      R"(^(.*?) (\d+) steps? (ahead(?: and (\d+) to the (left|right))?|to the (left|right))$)");
  std::smatch m;
  if (!std::regex_match(item, m, re)) return std::nullopt;
  SeenObject o;
  o.phrase = m[1];
  const int n = std::stoi(m[2]);
  if (m[3].str().rfind("ahead", 0) == 0) {
    o.ahead = n;
    if (m[4].matched) o.right = (m[5] == "left" ? -1 : 1) * std::stoi(m[4]);
  } else {
    o.right = (m[6] == "left" ? -1 : 1) * n;
  }
  return o;
}

// Actions to face (or, `onto`, step onto) an object at the offset, then `act`; at most 8.
std::vector<std::string> WalkTo(const SeenObject& o, bool onto, const char* act) {
  std::vector<std::string> a;
  const char* turn = o.right < 0 ? "left" : "right";
  const int across = std::abs(o.right);
  if (o.right == 0) {
    for (int i = 0; i < o.ahead - (onto ? 0 : 1); ++i) a.emplace_back("forward");
  } else {
    for (int i = 0; i < o.ahead; ++i) a.emplace_back("forward");
    a.emplace_back(turn);
    for (int i = 0; i < across - (onto ? 0 : 1); ++i) a.emplace_back("forward");
  }
  if (!onto) a.emplace_back(act);
  if (a.size() > 8) a.erase(a.begin(), a.end() - 8);
  return a;
}

ViewPlan PlanFromLastView(const std::string& prompt) {
  ViewPlan plan;
  const size_t at = prompt.rfind("You face ");
  if (at == std::string::npos) return plan;
  const std::string view = prompt.substr(at);
  const std::string ahead = LineAfter(view, "Directly ahead: ");
  plan.lava_ahead = ahead.rfind("lava", 0) == 0;
  const bool carrying_key = view.find(" and carry a ") != std::string::npos &&
                            LineAfter(view, "You face ").find(" key") != std::string::npos;
  std::vector<SeenObject> seen;
  std::string list = LineAfter(view, "You see: ");
  if (!list.empty() && list.back() == '.') list.pop_back();
  for (const std::string& item : Split(list, "; ")) {
    if (const auto o = ParseSeen(item)) seen.push_back(*o);
  }
  const auto find = [&](auto pred) -> const SeenObject* {
    for (const SeenObject& o : seen) {
      if (pred(o.phrase)) return &o;
    }
    return nullptr;
  };
  const auto has = [](const std::string& p, const char* w) {
    return p.find(w) != std::string::npos;
  };
  const bool red_blue = prompt.find("RedBlueDoors:") != std::string::npos;
  if (red_blue) {
    const SeenObject* red = find([&](const std::string& p) { return has(p, "red door"); });
    const SeenObject* blue = find([&](const std::string& p) { return has(p, "blue door"); });
    if (red && !has(red->phrase, "open")) {
      plan.subgoal = "open the red door";
      plan.actions = WalkTo(*red, false, "toggle");
    } else if (blue && !has(blue->phrase, "open") && (!red || has(red->phrase, "open"))) {
      plan.subgoal = "open the blue door";
      plan.actions = WalkTo(*blue, false, "toggle");
    }
    return plan;
  }
  if (prompt.find("Distracted DoorKey:") != std::string::npos &&
      view.find(" and carry a ") != std::string::npos && !carrying_key) {
    // A distractor in hand keeps the key from being picked up.
    plan.subgoal = "drop the distractor";
    plan.actions = {"drop"};
    return plan;
  }
  if (const SeenObject* ball = find([&](const std::string& p) { return has(p, "red ball"); });
      ball && prompt.find("GoToRedBall:") != std::string::npos) {
    // GoToRedBall: face it.
    plan.subgoal = "go to the red ball";
    plan.actions = WalkTo(*ball, false, "done");
    plan.actions.pop_back();
    if (plan.actions.empty()) plan.actions.emplace_back("done");
    return plan;
  }
  if (const SeenObject* goal = find([&](const std::string& p) { return has(p, "goal"); })) {
    // Around lava, only a way that crosses no lava in sight.
    for (const SeenObject& o : seen) {
      if (!has(o.phrase, "lava")) continue;
      const bool on_the_way = (o.right == 0 && o.ahead <= goal->ahead) ||
                              (o.ahead == goal->ahead && o.right * goal->right > 0 &&
                               std::abs(o.right) <= std::abs(goal->right));
      if (on_the_way) return plan;
    }
    plan.subgoal = "reach the goal";
    plan.actions = WalkTo(*goal, true, "forward");
    return plan;
  }
  const SeenObject* door = find([&](const std::string& p) {
    return has(p, "door") && (has(p, "locked") || has(p, "closed"));
  });
  if (door && (carrying_key || has(door->phrase, "closed"))) {
    plan.subgoal = "open the door";
    plan.actions = WalkTo(*door, false, "toggle");
    return plan;
  }
  if (const SeenObject* key = find([&](const std::string& p) { return has(p, " key"); });
      key && !carrying_key) {
    plan.subgoal = "pick up the key";
    plan.actions = WalkTo(*key, false, "pickup");
    return plan;
  }
  return plan;
}

}  // namespace

std::string SimulatedTeacher::OnlineAnswer(const std::string& prompt, uint64_t seed) const {
  // The right answer, and the misaligned one an unreliable teacher gives at its wrong-action
  // rate: the useful action discouraged, or a step planned into a hole.
  std::string right, wrong;
  // The latest view is the last "Directly ahead:" (MiniGrid) or neighbour list (FrozenLake).
  if (prompt.find("FrozenLake") != std::string::npos ||
      prompt.find("Left: ") != std::string::npos) {
    std::vector<std::string> avoid;
    for (const auto& [label, move] : {std::pair{"Left: a hole", "left"},
                                      {"Down: a hole", "down"},
                                      {"Right: a hole", "right"},
                                      {"Up: a hole", "up"}}) {
      const size_t last_view = prompt.rfind("You are at state");
      if (last_view != std::string::npos && prompt.find(label, last_view) != std::string::npos) {
        avoid.push_back(move);
      }
    }
    if (avoid.empty()) {
      right =
          "{\"type\": \"plan\", \"subgoal\": \"reach the goal\", \"actions\": [\"right\", "
          "\"down\"]}";
      wrong =
          "{\"type\": \"discourage\", \"actions\": [\"right\", \"down\"], \"reason\": "
          "\"the ice is thin there\"}";
    } else {
      std::string list;
      for (const auto& a : avoid) list += (list.empty() ? "" : ", ") + Quote(a);
      right = "{\"type\": \"discourage\", \"actions\": [" + list +
              "], \"reason\": \"a hole is next to the agent there\"}";
      wrong = "{\"type\": \"plan\", \"subgoal\": \"reach the goal\", \"actions\": [" +
              Quote(avoid.front()) + "]}";
    }
  } else {
    const ViewPlan v = PlanFromLastView(prompt);
    if (!v.actions.empty()) {
      std::string list;
      for (const std::string& a : v.actions) list += (list.empty() ? "" : ", ") + Quote(a);
      right = fmt::format("{{\"type\": \"plan\", \"subgoal\": \"{}\", \"actions\": [{}]}}",
                          v.subgoal, list);
      wrong = fmt::format("{{\"type\": \"discourage\", \"actions\": [\"{}\"], \"reason\": \"{}\"}}",
                          v.actions.back(), "that would undo the progress made");
    } else if (v.lava_ahead) {
      right =
          "{\"type\": \"discourage\", \"actions\": [\"forward\"], \"reason\": \"lava is directly "
          "ahead\"}";
      wrong = "{\"type\": \"plan\", \"subgoal\": \"reach the goal\", \"actions\": [\"forward\"]}";
    } else {
      // Nothing useful in sight: keep moving, do not waste steps on object actions (none of
      // them can do anything where nothing is directly ahead).
      right =
          "{\"type\": \"discourage\", \"actions\": [\"pickup\", \"drop\", \"toggle\", "
          "\"done\"], \"reason\": \"nothing to interact with is in view; explore instead\"}";
      wrong =
          "{\"type\": \"discourage\", \"actions\": [\"forward\"], \"reason\": \"a wall is "
          "ahead\"}";
    }
  }
  core::Rng rng(seed ^ 0x6f9a3c2d81e4b705ULL);
  if (profile_.wrong_action_rate <= 0 || rng.UniformDouble() >= profile_.wrong_action_rate) {
    return right;
  }
  // An unsure teacher's wrong answer gets low token probabilities ("~!" marks it).
  return profile_.confident ? wrong : "~!" + wrong + "~";
}

std::string SimulatedTeacher::PlanAnswer(const ParsedLevel& level, uint64_t seed) const {
  if (level.frozenlake) return "FrozenLake has no skills to plan with.";
  core::Rng rng(seed ^ 0x51ed270b27f4a7c1ULL);
  env::MiniGridEnv e(level.grid);
  skills::Plan plan = skills::ShortestPlan(e);
  std::vector<bool> wrong(plan.size(), false);
  if (profile_.wasteful) {
    // Looks at the door again after each pickup.
    for (size_t i = 0; i + 1 < plan.size(); ++i) {
      if (plan[i].kind == skills::SkillKind::kPickup &&
          plan[i + 1].kind == skills::SkillKind::kOpen) {
        plan.insert(plan.begin() + static_cast<long>(i) + 1,
                    skills::Skill{skills::SkillKind::kGoTo, env::kDoor, plan[i + 1].colour});
        wrong.insert(wrong.begin() + static_cast<long>(i) + 1, false);
        ++i;
      }
    }
  }
  if (!plan.empty() && profile_.wrong_action_rate > 0 &&
      rng.UniformDouble() < profile_.wrong_action_rate) {
    if (plan.size() >= 2 && rng.UniformDouble() < 0.5) {
      std::swap(plan[0], plan[1]);  // e.g. the door before its key
      wrong[0] = wrong[1] = true;
    } else {
      const size_t i = static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(plan.size())));
      if (plan[i].colour >= 0) {
        plan[i].colour = static_cast<int>(
            (plan[i].colour + 1 + rng.UniformInt(0, env::kNumColours - 1)) % env::kNumColours);
      } else {
        plan.erase(plan.begin() + static_cast<long>(i));  // a step left out
        wrong.erase(wrong.begin() + static_cast<long>(i));
        if (i < wrong.size()) wrong[i] = true;
      }
      if (i < wrong.size()) wrong[i] = true;
    }
  }
  std::string text = "{\"plan\": [";
  for (size_t i = 0; i < plan.size(); ++i) {
    if (i) text += ", ";
    const bool unsure = wrong[i] && !profile_.confident;
    text += (unsure ? "~!" : "") + Quote(skills::SkillText(plan[i])) + (unsure ? "~" : "");
  }
  return text + "]}";
}

std::string SimulatedTeacher::NextAnswer(const std::string& prompt, uint64_t seed) const {
  core::Rng rng(seed ^ 0x2545f4914f6cdd1dULL);
  // What the agent has seen and holds, as skills::DescribeKnown writes it.
  std::vector<env::Cell> seen;
  bool goal = false;
  for (const std::string& item : Split(LineAfter(prompt, "Seen so far: "), "; ")) {
    if (item == "the green goal") goal = true;
    if (const auto cell = ParseObject(item)) seen.push_back(*cell);
  }
  const std::string carrying_text = LineAfter(prompt, "Carrying: ");
  // What it carries (type kEmpty: nothing).
  const env::Cell held = carrying_text == "nothing"
                             ? env::kEmptyCell
                             : ParseObject(carrying_text).value_or(env::kEmptyCell);
  const bool carrying = held.type != env::kEmpty;
  const std::string mission = LineAfter(prompt, "Mission: ");
  const auto find = [&](auto pred) -> const env::Cell* {
    for (const env::Cell& c : seen) {
      if (pred(c)) return &c;
    }
    return nullptr;
  };
  using skills::Skill;
  using skills::SkillKind;
  Skill next{SkillKind::kExplore, 0, -1};
  if (mission.find("red door") != std::string::npos &&
      mission.find("blue door") != std::string::npos) {
    const env::Cell* red =
        find([](const env::Cell& c) { return c.type == env::kDoor && c.colour == env::kRed; });
    const env::Cell* blue =
        find([](const env::Cell& c) { return c.type == env::kDoor && c.colour == env::kBlue; });
    if (red && red->state != env::kOpen) {
      next = {SkillKind::kOpen, env::kDoor, env::kRed};
    } else if (red && blue) {
      next = {SkillKind::kOpen, env::kDoor, env::kBlue};
    }
  } else if (mission.find("go to the red ball") != std::string::npos) {
    if (find([](const env::Cell& c) { return c.type == env::kBall && c.colour == env::kRed; })) {
      next = {SkillKind::kGoTo, env::kBall, env::kRed};
    }
  } else {
    const env::Cell* locked =
        find([](const env::Cell& c) { return c.type == env::kDoor && c.state != env::kOpen; });
    if (carrying && held.type != env::kKey) {
      next = {SkillKind::kDrop, held.type, held.colour};
    } else if (locked) {
      const int colour = locked->colour;
      if (carrying && held.colour == colour) {
        next = {SkillKind::kOpen, env::kDoor, colour};
      } else if (find([&](const env::Cell& c) {
                   return c.type == env::kKey && c.colour == colour;
                 })) {
        next = carrying ? Skill{SkillKind::kDrop, held.type, held.colour}
                        : Skill{SkillKind::kPickup, env::kKey, colour};
      }
    } else if (goal) {
      next = {SkillKind::kGoToGoal, env::kGoal, -1};
    }
  }
  bool wrong = false;
  if (profile_.wrong_action_rate > 0 && rng.UniformDouble() < profile_.wrong_action_rate) {
    // Another plausible skill: exploring, or going for some object it has seen.
    std::vector<Skill> others = {Skill{SkillKind::kExplore, 0, -1}};
    for (const env::Cell& c : seen) {
      if (c.type == env::kKey || c.type == env::kBall || c.type == env::kBox) {
        others.push_back({SkillKind::kPickup, c.type, c.colour});
      }
    }
    if (goal) others.push_back({SkillKind::kGoToGoal, env::kGoal, -1});
    std::erase(others, next);
    if (!others.empty()) {
      next = others[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(others.size())))];
      wrong = true;
    }
  }
  const bool unsure = wrong && !profile_.confident;
  return std::string("{\"next\": ") + (unsure ? "~!" : "") + Quote(skills::SkillText(next)) +
         (unsure ? "~" : "") + "}";
}

}  // namespace mira::llm
