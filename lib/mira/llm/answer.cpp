#include "mira/llm/answer.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>

#include "mira/core/json_depth.h"
#include "mira/env/minigrid.h"
#include "mira/memory/tokens.h"

namespace mira::llm {
namespace {

using nlohmann::json;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  // Collapse separators: "move_forward", "move-forward", "Move  forward" -> "move forward".
  std::string out;
  for (char c : s) {
    const bool sep = c == '_' || c == '-' || std::isspace(static_cast<unsigned char>(c));
    if (sep) {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += c;
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

bool Fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

int ParseDirection(const json& v) {
  if (v.is_number_integer()) {
    const int d = v.get<int>();
    return d >= 0 && d < 4 ? d : -1;
  }
  if (!v.is_string()) return -1;
  const std::string s = Lower(v.get<std::string>());
  if (s == "east" || s == "right" || s == "e") return 0;
  if (s == "south" || s == "down" || s == "s") return 1;
  if (s == "west" || s == "left" || s == "w") return 2;
  if (s == "north" || s == "up" || s == "n") return 3;
  return -1;
}

// "yellow key", "the yellow key", "none", "nothing", "" -> type and colour.
bool ParseCarried(const std::string& text, uint8_t& type, uint8_t& colour) {
  type = 0;
  colour = 0;
  std::string s = Lower(text);
  if (s.rfind("a ", 0) == 0) s = s.substr(2);
  if (s.rfind("the ", 0) == 0) s = s.substr(4);
  if (s.empty() || s == "none" || s == "nothing" || s == "null" || s == "empty") return true;
  int found_type = -1, found_colour = -1;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t end = std::min(s.find(' ', start), s.size());
    const std::string w = s.substr(start, end - start);
    for (int t = env::kKey; t <= env::kBox; ++t) {
      if (w == env::TypeName(t)) found_type = t;
    }
    for (int c = 0; c < env::kNumColours; ++c) {
      if (w == env::ColourName(c) || (w == "gray" && c == env::kGrey)) found_colour = c;
    }
    start = end + 1;
  }
  if (found_type < 0) return false;
  type = static_cast<uint8_t>(found_type);
  colour = static_cast<uint8_t>(found_colour < 0 ? env::kGrey : found_colour);
  return true;
}

bool ParseActions(const json& v, const std::string& env, std::vector<int>& out, std::string* why) {
  if (!v.is_array()) return Fail(why, "\"actions\" must be an array");
  if (v.size() > kMaxSegmentActions) {
    return Fail(why, fmt::format("{} actions (at most {})", v.size(), kMaxSegmentActions));
  }
  for (const json& a : v) {
    const std::string name = a.is_string() ? a.get<std::string>() : a.dump();
    const int action = ParseAction(name, env);
    if (action < 0) return Fail(why, "unknown action " + a.dump());
    out.push_back(action);
  }
  return true;
}

std::optional<json> ParseObject(std::string_view text, std::string* why) {
  if (text.size() > kMaxAnswerBytes) {
    Fail(why, fmt::format("answer of {} bytes (at most {})", text.size(), kMaxAnswerBytes));
    return std::nullopt;
  }
  const std::optional<std::string> object = ExtractJsonObject(text);
  if (!object) {
    Fail(why, "no JSON object in the answer");
    return std::nullopt;
  }
  return json::parse(*object);
}

}  // namespace

std::optional<std::string> ExtractJsonObject(std::string_view text) {
  if (text.size() > kMaxAnswerBytes) return std::nullopt;
  // At most this many candidate starts, so a pathological answer ("{{{{...") costs linear time
  // times a constant, not quadratic.
  constexpr int kMaxCandidates = 16;
  int candidates = 0;
  for (size_t begin = text.find('{');
       begin != std::string_view::npos && candidates < kMaxCandidates;
       begin = text.find('{', begin + 1), ++candidates) {
    // The matching brace, minding strings and escapes; the nesting depth on the way (JSON
    // deeper than core::kMaxJsonDepth is not parsed: the parser recurses per level).
    int braces = 0, depth = 0, deepest = 0;
    core::JsonStringTracker strings;
    size_t end = std::string_view::npos;
    for (size_t i = begin; i < text.size(); ++i) {
      const char c = text[i];
      if (!strings.Outside(c)) continue;
      if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
      if ((c == ']' || c == '}') && depth > 0) --depth;
      if (c == '{') ++braces;
      if (c == '}' && --braces == 0) {
        end = i;
        break;
      }
    }
    if (end == std::string_view::npos || deepest > core::kMaxJsonDepth) continue;
    const std::string candidate(text.substr(begin, end - begin + 1));
    if (json::accept(candidate)) return candidate;
  }
  return std::nullopt;
}

int ParseAction(const std::string& name, const std::string& env) {
  // A sign is not a separator: "-1" is no action.
  if (name.find('-') != std::string::npos &&
      name.find_first_of("0123456789") != std::string::npos) {
    return -1;
  }
  const std::string s = Lower(name);
  const env::EnvDescription& d = env::DescribeEnv(env);
  for (size_t a = 0; a < d.action_names.size(); ++a) {
    if (s == d.action_names[a]) return static_cast<int>(a);
    const std::vector<std::string>& words = d.action_words[a];
    if (std::find(words.begin(), words.end(), s) != words.end()) return static_cast<int>(a);
  }
  return -1;
}

std::optional<OfflineAnswer> ParseOfflineAnswer(std::string_view text, const std::string& env,
                                                std::string* why) {
  try {
    const std::optional<json> doc = ParseObject(text, why);
    if (!doc) return std::nullopt;
    OfflineAnswer a;
    if (const auto sub = doc->find("subgoals"); sub != doc->end()) {
      if (!sub->is_array()) return Fail(why, "\"subgoals\" must be an array"), std::nullopt;
      if (sub->size() > kMaxSubgoals) return Fail(why, "too many subgoals"), std::nullopt;
      for (const json& s : *sub) {
        if (!s.is_string() || s.get<std::string>().empty()) {
          return Fail(why, "a subgoal must be a non-empty string"), std::nullopt;
        }
        a.subgoals.push_back(s.get<std::string>());
      }
    }
    const auto segs = doc->find("segments");
    if (segs == doc->end() || !segs->is_array() || segs->empty()) {
      return Fail(why, "no \"segments\" array"), std::nullopt;
    }
    if (segs->size() > kMaxSegments) return Fail(why, "too many segments"), std::nullopt;
    const bool grid_world = env::DescribeEnv(env).grid_world;
    for (size_t i = 0; i < segs->size(); ++i) {
      const json& s = (*segs)[i];
      const std::string where = fmt::format("segment {}: ", i + 1);
      if (!s.is_object()) return Fail(why, where + "not an object"), std::nullopt;
      AnswerSegment seg;
      seg.subgoal = s.value("subgoal", std::string());
      if (seg.subgoal.empty()) seg.subgoal = a.subgoals.empty() ? "" : a.subgoals.back();
      if (seg.subgoal.empty()) return Fail(why, where + "no subgoal"), std::nullopt;
      const auto start = s.find("start");
      if (start == s.end() || !start->is_object()) {
        return Fail(why, where + "no \"start\" object"), std::nullopt;
      }
      const auto x = start->find("x"), y = start->find("y");
      if (x == start->end() || y == start->end() || !x->is_number_integer() ||
          !y->is_number_integer()) {
        return Fail(why, where + "start needs integer x and y"), std::nullopt;
      }
      const int64_t sx = x->get<int64_t>(), sy = y->get<int64_t>();
      if (sx < 0 || sy < 0 || sx >= env::kMaxGridSide || sy >= env::kMaxGridSide) {
        return Fail(why, where + fmt::format("start ({}, {}) is outside any level", sx, sy)),
               std::nullopt;
      }
      seg.start.x = static_cast<int>(sx);
      seg.start.y = static_cast<int>(sy);
      if (grid_world) {
        const auto d = start->find("dir");
        const int dir = d == start->end() ? -1 : ParseDirection(*d);
        if (dir < 0) return Fail(why, where + "start needs a direction"), std::nullopt;
        seg.start.dir = dir;
        if (const auto c = s.find("carrying"); c != s.end() && !c->is_null()) {
          if (!c->is_string() || !ParseCarried(c->get<std::string>(), seg.start.carrying_type,
                                               seg.start.carrying_colour)) {
            return Fail(why, where + "unknown carried object " + c->dump()), std::nullopt;
          }
        }
        if (const auto doors = s.find("doors"); doors != s.end() && doors->is_array()) {
          if (doors->size() > env::kMaxSymbolicDoors) {
            return Fail(why, where + "too many doors"), std::nullopt;
          }
          seg.doors_given = true;
          seg.start.num_doors = static_cast<uint8_t>(doors->size());
          for (size_t k = 0; k < doors->size(); ++k) {
            const std::string st =
                (*doors)[k].is_string() ? Lower((*doors)[k].get<std::string>()) : "";
            const int code = st == "open"     ? env::kOpen
                             : st == "closed" ? env::kClosed
                             : st == "locked" ? env::kLocked
                                              : -1;
            if (code < 0)
              return Fail(why, where + "bad door state " + (*doors)[k].dump()), std::nullopt;
            seg.start.door_states[k] = static_cast<uint8_t>(code);
          }
        }
      }
      const auto actions = s.find("actions");
      if (actions == s.end()) return Fail(why, where + "no \"actions\""), std::nullopt;
      std::string reason;
      if (!ParseActions(*actions, env, seg.actions, &reason)) {
        return Fail(why, where + reason), std::nullopt;
      }
      if (seg.actions.empty()) return Fail(why, where + "no actions"), std::nullopt;
      a.segments.push_back(std::move(seg));
    }
    return a;
  } catch (const std::exception& e) {
    Fail(why, std::string("malformed answer: ") + e.what());
    return std::nullopt;
  }
}

std::optional<OnlineAnswer> ParseOnlineAnswer(std::string_view text, const std::string& env,
                                              std::string* why) {
  try {
    const std::optional<json> doc = ParseObject(text, why);
    if (!doc) return std::nullopt;
    OnlineAnswer a;
    const std::string type = Lower(doc->value("type", std::string()));
    if (type == "plan") {
      a.kind = OnlineAnswer::Kind::kPlan;
    } else if (type == "discourage" || type == "avoid") {
      a.kind = OnlineAnswer::Kind::kDiscourage;
    } else {
      return Fail(why, "\"type\" must be \"plan\" or \"discourage\""), std::nullopt;
    }
    a.subgoal = doc->value("subgoal", std::string());
    const auto actions = doc->find("actions");
    if (actions == doc->end()) return Fail(why, "no \"actions\""), std::nullopt;
    std::string reason;
    if (!ParseActions(*actions, env, a.actions, &reason)) return Fail(why, reason), std::nullopt;
    if (a.actions.empty()) return Fail(why, "no actions"), std::nullopt;
    if (a.kind == OnlineAnswer::Kind::kDiscourage) {
      std::sort(a.actions.begin(), a.actions.end());
      a.actions.erase(std::unique(a.actions.begin(), a.actions.end()), a.actions.end());
    }
    return a;
  } catch (const std::exception& e) {
    Fail(why, std::string("malformed answer: ") + e.what());
    return std::nullopt;
  }
}

std::optional<skills::Plan> ParsePlanAnswer(std::string_view text, std::string* why) {
  try {
    const std::optional<json> doc = ParseObject(text, why);
    if (!doc) return std::nullopt;
    const auto steps = doc->find("plan");
    if (steps == doc->end() || !steps->is_array()) {
      return Fail(why, "no \"plan\" list"), std::nullopt;
    }
    if (steps->empty()) return Fail(why, "an empty plan"), std::nullopt;
    if (steps->size() > kMaxSubgoals) {
      return Fail(why, fmt::format("a plan of {} steps (at most {})", steps->size(), kMaxSubgoals)),
             std::nullopt;
    }
    skills::Plan plan;
    for (const json& step : *steps) {
      if (!step.is_string()) return Fail(why, "a plan step that is not a string"), std::nullopt;
      std::string reason;
      const auto skill = skills::ParseSkill(step.get<std::string>(), &reason);
      if (!skill) return Fail(why, reason), std::nullopt;
      plan.push_back(*skill);
    }
    return plan;
  } catch (const std::exception& e) {
    Fail(why, std::string("malformed answer: ") + e.what());
    return std::nullopt;
  }
}

std::optional<skills::Skill> ParseNextAnswer(std::string_view text, std::string* why) {
  try {
    const std::optional<json> doc = ParseObject(text, why);
    if (!doc) return std::nullopt;
    const auto next = doc->find("next");
    if (next == doc->end() || !next->is_string()) {
      return Fail(why, "no \"next\" skill"), std::nullopt;
    }
    std::string reason;
    auto skill = skills::ParseSkill(next->get<std::string>(), &reason);
    if (!skill) Fail(why, reason);
    return skill;
  } catch (const std::exception& e) {
    Fail(why, std::string("malformed answer: ") + e.what());
    return std::nullopt;
  }
}

std::string Canonical(const OfflineAnswer& a) {
  std::string out = "subgoals:";
  for (const std::string& s : a.subgoals) out += fmt::format(" {}", memory::ParseSubgoalTokens(s));
  for (const AnswerSegment& s : a.segments) {
    out += fmt::format("|{} {},{},{} c{}.{}", memory::ParseSubgoalTokens(s.subgoal), s.start.x,
                       s.start.y, s.start.dir, s.start.carrying_type, s.start.carrying_colour);
    if (s.doors_given) {
      out += " d";
      for (int d = 0; d < s.start.num_doors && d < env::kMaxSymbolicDoors; ++d) {
        out += fmt::format("{}", s.start.door_states[d]);
      }
    }
    out += ":";
    for (int act : s.actions) out += fmt::format("{}", act);
  }
  return out;
}

std::string Canonical(const OnlineAnswer& a) {
  std::string out = a.kind == OnlineAnswer::Kind::kPlan ? "plan:" : "discourage:";
  for (int act : a.actions) out += fmt::format("{}", act);
  return out;
}

}  // namespace mira::llm
