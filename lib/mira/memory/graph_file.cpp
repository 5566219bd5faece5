#include "mira/memory/graph_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "mira/core/config.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/json_depth.h"
#include "mira/env/minigrid.h"

namespace mira::memory {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "mira-graph";
constexpr std::array<const char*, 3> kDoorStates = {"open", "closed", "locked"};

// Every field a graph document may hold, per object: anything else is refused (a misspelled
// "confidance" must not silently become the default). A new field is one more name here.
constexpr const char* kDocumentFields[] = {
    "format",  "version",      "env",          "iteration", "total_timesteps", "episode_clock",
    "next_id", "level_clocks", "stage_clocks", "goals",     "segments",
};
constexpr const char* kGoalFields[] = {"id", "text", "final", "tokens", "subgoals"};
constexpr const char* kSegmentFields[] = {
    "id",          "zeta",    "level",    "source", "confidence", "r_hat", "accesses",
    "last_access", "created", "carrying", "doors",  "steps",      "frame", "anchor",
};

// Throws with the file name and where in the document.
[[noreturn]] void Fail(const std::string& name, const std::string& where, const std::string& what) {
  throw core::RuntimeError(name + ": " + (where.empty() ? "" : where + ": ") + what);
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

// "yellow key" -> (type, colour); "none" or "" -> nothing.
bool ParseCarrying(const std::string& text, uint8_t& type, uint8_t& colour) {
  type = 0;
  colour = 0;
  if (text.empty() || text == "none" || text == "nothing") return true;
  const size_t space = text.find(' ');
  const std::string c = space == std::string::npos ? "" : text.substr(0, space);
  const std::string t = space == std::string::npos ? text : text.substr(space + 1);
  int found_type = -1;
  for (int i = env::kKey; i <= env::kBox; ++i) {
    if (t == env::TypeName(i)) found_type = i;
  }
  if (found_type < 0) return false;
  int found_colour = c.empty() ? env::kGrey : -1;
  for (int i = 0; i < env::kNumColours; ++i) {
    if (c == env::ColourName(i)) found_colour = i;
  }
  if (found_colour < 0) return false;
  type = static_cast<uint8_t>(found_type);
  colour = static_cast<uint8_t>(found_colour);
  return true;
}

std::string CarryingText(const env::SymbolicState& s) {
  if (s.carrying_type == 0) return "";
  return std::string(env::ColourName(s.carrying_colour)) + " " + env::TypeName(s.carrying_type);
}

const json& Field(const json& obj, const char* key, const std::string& name,
                  const std::string& where) {
  const auto it = obj.find(key);
  if (it == obj.end()) Fail(name, where, std::string("missing \"") + key + "\"");
  return *it;
}

int64_t IntField(const json& v, const std::string& name, const std::string& where,
                 const char* key) {
  if (!v.is_number_integer()) Fail(name, where, std::string("\"") + key + "\" must be an integer");
  return v.get<int64_t>();
}

double UnitField(const json& v, const std::string& name, const std::string& where,
                 const char* key) {
  if (!v.is_number()) Fail(name, where, std::string("\"") + key + "\" must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < 0.0 || d > 1.0) {
    Fail(name, where, fmt::format("\"{}\" must be in [0, 1], got {}", key, d));
  }
  return d;
}

std::string StringField(const json& v, const std::string& name, const std::string& where,
                        const char* key) {
  if (!v.is_string()) Fail(name, where, std::string("\"") + key + "\" must be a string");
  return v.get<std::string>();
}

// Refuses a field of `obj` that `known` does not list, suggesting the closest known name as
// config keys do: "prior.json: segment 4: unknown field "confidance"; did you mean "confidence"?".
template <size_t N>
void CheckFields(const json& obj, const char* const (&known)[N], const std::string& name,
                 const std::string& where) {
  for (const auto& item : obj.items()) {
    const std::string& key = item.key();
    if (std::find_if(std::begin(known), std::end(known), [&](const char* k) { return key == k; }) !=
        std::end(known)) {
      continue;
    }
    const std::string best =
        core::ClosestMatch(key, std::vector<std::string>(std::begin(known), std::end(known)),
                           core::SuggestionDistance(key));
    std::string all;
    for (const char* k : known) all += (all.empty() ? "" : ", ") + std::string(k);
    const std::string hint =
        !best.empty() ? "; did you mean \"" + best + "\"?" : " (known: " + all + ")";
    Fail(name, where, "unknown field " + json(key).dump() + hint);
  }
}

// The document as a JSON object, depth-checked before parsing; throws naming `name`.
json ParseDocument(std::string_view text, const std::string& name) {
  if (core::JsonNestingDepth(text) > core::kMaxJsonDepth) {
    Fail(name, "", "JSON nested more deeply than a graph file can be");
  }
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for a number like 1e999
    Fail(name, "", std::string("not valid JSON (") + e.what() + ")");
  }
  if (!doc.is_object()) Fail(name, "", "expected a JSON object");
  return doc;
}

SnapshotInfo SnapshotOf(const json& doc, const std::string& name) {
  SnapshotInfo info;
  if (doc.contains("iteration")) info.iteration = IntField(doc["iteration"], name, "", "iteration");
  if (doc.contains("total_timesteps"))
    info.total_timesteps = IntField(doc["total_timesteps"], name, "", "total_timesteps");
  return info;
}

}  // namespace

GraphFile ParseGraph(std::string_view text, const std::string& name) {
  const json doc = ParseDocument(text, name);
  const auto format = doc.find("format");
  if (format == doc.end() || *format != kFormat) {
    Fail(name, "", "not a mira graph file (\"format\" must be \"mira-graph\")");
  }
  CheckFields(doc, kDocumentFields, name, "");
  const json& version = Field(doc, "version", name, "");
  if (!version.is_number_integer() || version.get<int64_t>() != kGraphFormatVersion) {
    Fail(name, "",
         fmt::format("unsupported graph format version {} (this build reads version {})",
                     version.dump(), kGraphFormatVersion));
  }
  GraphFile out;
  out.snapshot = SnapshotOf(doc, name);
  out.env = StringField(Field(doc, "env", name, ""), name, "", "env");
  if (env::FindEnv(out.env) == nullptr) Fail(name, "", "unknown env '" + out.env + "'");
  const std::vector<std::string>& action_names = env::ActionNames(out.env);
  Graph& g = out.graph;

  // Goals and subgoals.
  std::set<std::string> ids;
  if (const auto goals = doc.find("goals"); goals != doc.end()) {
    if (!goals->is_array()) Fail(name, "", "\"goals\" must be an array");
    for (size_t i = 0; i < goals->size(); ++i) {
      const json& node = (*goals)[i];
      std::string where = fmt::format("goal #{}", i + 1);
      if (!node.is_object()) Fail(name, where, "expected an object");
      if (const auto id = node.find("id"); id != node.end() && id->is_string()) {
        where = "goal '" + id->get<std::string>() + "'";
      }
      CheckFields(node, kGoalFields, name, where);
      GoalNode gn;
      gn.id = StringField(Field(node, "id", name, where), name, where, "id");
      where = "goal '" + gn.id + "'";
      if (gn.id.empty() || !ids.insert(gn.id).second) Fail(name, where, "duplicate or empty id");
      gn.text = StringField(Field(node, "text", name, where), name, where, "text");
      if (const auto f = node.find("final"); f != node.end()) {
        if (!f->is_boolean()) Fail(name, where, "\"final\" must be true or false");
        gn.final_goal = f->get<bool>();
      }
      if (const auto t = node.find("tokens"); t != node.end()) {
        if (!t->is_array()) Fail(name, where, "\"tokens\" must be an array of strings");
        for (const json& tok : *t) {
          const auto bit = tok.is_string() ? TokenBit(tok.get<std::string>()) : std::nullopt;
          if (!bit) {
            Fail(name, where,
                 "unknown token " + tok.dump() + " (known: " + Join(TokenVocabulary()) + ")");
          }
          gn.tokens |= *bit;
        }
      } else {
        gn.tokens = ParseSubgoalTokens(gn.text);
      }
      if (const auto sub = node.find("subgoals"); sub != node.end()) {
        if (!sub->is_array()) Fail(name, where, "\"subgoals\" must be an array of ids");
        for (const json& s : *sub) gn.subgoals.push_back(StringField(s, name, where, "subgoals"));
      }
      g.AddGoal(std::move(gn));
    }
    for (const GoalNode& gn : g.Goals()) {
      for (const std::string& s : gn.subgoals) {
        if (!ids.count(s)) Fail(name, "goal '" + gn.id + "'", "unknown subgoal '" + s + "'");
      }
    }
  }

  // Segments.
  if (const auto segments = doc.find("segments"); segments != doc.end()) {
    if (!segments->is_array()) Fail(name, "", "\"segments\" must be an array");
    std::set<uint64_t> seen;
    std::vector<Segment> parsed;
    for (size_t i = 0; i < segments->size(); ++i) {
      const json& node = (*segments)[i];
      std::string where = fmt::format("segment #{}", i + 1);
      if (!node.is_object()) Fail(name, where, "expected an object");
      Segment s;
      if (const auto id = node.find("id"); id != node.end()) {
        const int64_t v = IntField(*id, name, where, "id");
        if (v <= 0) Fail(name, where, "\"id\" must be positive");
        s.id = static_cast<uint64_t>(v);
        where = fmt::format("segment {}", s.id);
        if (!seen.insert(s.id).second) Fail(name, where, "duplicate id");
      }
      CheckFields(node, kSegmentFields, name, where);
      s.zeta = StringField(Field(node, "zeta", name, where), name, where, "zeta");
      if (!ids.count(s.zeta))
        Fail(name, where, "\"zeta\" names no goal or subgoal: '" + s.zeta + "'");
      const json& level = Field(node, "level", name, where);
      if (level.is_string() && level.get<std::string>() == "any") {
        s.level.reset();
      } else if (level.is_number_unsigned() || (level.is_number_integer() && level >= 0)) {
        s.level = level.get<uint64_t>();
      } else {
        Fail(name, where, "\"level\" must be a level seed or \"any\"");
      }
      if (const auto f = node.find("frame"); f != node.end()) {
        const std::string frame = StringField(*f, name, where, "frame");
        const auto parsed_frame = ParseFrame(frame);
        if (!parsed_frame)
          Fail(name, where, "unknown frame '" + frame + "' (expected level or target)");
        s.frame = *parsed_frame;
      }
      if (s.frame == Frame::kTarget) {
        const int64_t anchor = IntField(Field(node, "anchor", name, where), name, where, "anchor");
        if (anchor < 0 || anchor > 64)
          Fail(name, where, "\"anchor\" must be a plan stage in [0, 64]");
        s.anchor = static_cast<int>(anchor);
      } else if (node.contains("anchor")) {
        Fail(name, where, "\"anchor\" is only for segments with \"frame\": \"target\"");
      }
      const std::string source =
          StringField(Field(node, "source", name, where), name, where, "source");
      const auto src = ParseSource(source);
      if (!src)
        Fail(name, where,
             "unknown source '" + source + "' (expected offline_llm, online_llm or agent)");
      s.source = *src;
      s.confidence = node.contains("confidence")
                         ? UnitField(node["confidence"], name, where, "confidence")
                         : 1.0;
      s.r_hat =
          node.contains("r_hat") ? UnitField(node["r_hat"], name, where, "r_hat") : kRHatUnknown;
      if (node.contains("accesses"))
        s.accesses = IntField(node["accesses"], name, where, "accesses");
      if (node.contains("last_access"))
        s.last_access = IntField(node["last_access"], name, where, "last_access");
      if (node.contains("created")) s.created = IntField(node["created"], name, where, "created");
      env::SymbolicState start;
      if (const auto c = node.find("carrying"); c != node.end()) {
        const std::string carry = StringField(*c, name, where, "carrying");
        if (!ParseCarrying(carry, start.carrying_type, start.carrying_colour)) {
          Fail(name, where,
               "\"carrying\" must be \"<colour> <key|ball|box>\" or \"none\", got '" + carry + "'");
        }
      }
      if (const auto d = node.find("doors"); d != node.end()) {
        if (!d->is_array() || d->size() > env::kMaxSymbolicDoors) {
          Fail(name, where,
               fmt::format("\"doors\" must be an array of at most {} door states",
                           env::kMaxSymbolicDoors));
        }
        start.num_doors = static_cast<uint8_t>(d->size());
        for (size_t k = 0; k < d->size(); ++k) {
          const std::string st = StringField((*d)[k], name, where, "doors");
          int code = -1;
          for (size_t c = 0; c < kDoorStates.size(); ++c) {
            if (st == kDoorStates[c]) code = static_cast<int>(c);
          }
          if (code < 0)
            Fail(name, where, "door state '" + st + "' (expected open, closed or locked)");
          start.door_states[k] = static_cast<uint8_t>(code);
        }
      } else {
        start.num_doors = kLevelDoors;  // filled in when the level is known
      }
      const json& steps = Field(node, "steps", name, where);
      if (!steps.is_array() || steps.empty())
        Fail(name, where, "\"steps\" must be a non-empty array");
      for (size_t k = 0; k < steps.size(); ++k) {
        const json& st = steps[k];
        const std::string sw = where + fmt::format(", step {}", k + 1);
        if (!st.is_array() || st.size() != 4 || !st[0].is_number_integer() ||
            !st[1].is_number_integer() || !st[2].is_number_integer()) {
          Fail(name, sw, "expected [x, y, dir, action]");
        }
        const int64_t x = st[0].get<int64_t>(), y = st[1].get<int64_t>(),
                      dir = st[2].get<int64_t>();
        // Target-frame cells are offsets from the target, so they may be negative.
        const int64_t lowest = s.frame == Frame::kTarget ? -env::kMaxGridSide : 0;
        if (x < lowest || y < lowest || x >= env::kMaxGridSide || y >= env::kMaxGridSide) {
          Fail(name, sw,
               fmt::format("cell ({}, {}) is outside any level{}", x, y,
                           s.frame == Frame::kTarget ? " (as an offset from its target)" : ""));
        }
        if (dir < 0 || dir > 3) Fail(name, sw, fmt::format("direction {} (expected 0-3)", dir));
        int action = -1;
        if (st[3].is_string()) {
          for (size_t a = 0; a < action_names.size(); ++a) {
            if (st[3].get<std::string>() == action_names[a]) action = static_cast<int>(a);
          }
        }
        if (action < 0) {
          Fail(name, sw,
               "unknown action " + st[3].dump() + " (expected " + Join(action_names) + ")");
        }
        Step step;
        step.state = start;
        step.state.x = static_cast<int>(x);
        step.state.y = static_cast<int>(y);
        step.state.dir = static_cast<int>(dir);
        step.action = action;
        s.steps.push_back(step);
      }
      parsed.push_back(std::move(s));
    }
    // Segments without an id get ids after every explicit one.
    uint64_t next = seen.empty() ? 1 : *seen.rbegin() + 1;
    for (Segment& s : parsed) {
      if (s.id == 0) s.id = next++;
      g.Insert(std::move(s));
    }
  }
  int64_t clock = 0;
  std::map<uint64_t, int64_t> level_clocks;
  if (const auto v = doc.find("episode_clock"); v != doc.end())
    clock = IntField(*v, name, "", "episode_clock");
  if (const auto v = doc.find("level_clocks"); v != doc.end()) {
    if (!v->is_object()) Fail(name, "", "\"level_clocks\" must map level seeds to episode counts");
    for (const auto& [k, count] : v->items()) {
      uint64_t level = 0;
      try {
        size_t used = 0;
        level = std::stoull(k, &used);
        if (used != k.size()) throw std::invalid_argument(k);
      } catch (const std::exception&) {
        Fail(name, "level_clocks", "\"" + k + "\" is not a level seed");
      }
      level_clocks[level] = IntField(count, name, "level_clocks", k.c_str());
    }
  }
  std::map<int, int64_t> stage_clocks;
  if (const auto v = doc.find("stage_clocks"); v != doc.end()) {
    if (!v->is_object()) {
      Fail(name, "", "\"stage_clocks\" must map plan stages to episode counts");
    }
    for (const auto& [k, count] : v->items()) {
      int stage = -1;
      try {
        size_t used = 0;
        stage = std::stoi(k, &used);
        if (used != k.size() || stage < 0) throw std::invalid_argument(k);
      } catch (const std::exception&) {
        Fail(name, "stage_clocks", "\"" + k + "\" is not a plan stage (0, 1, 2, ...)");
      }
      stage_clocks[stage] = IntField(count, name, "stage_clocks", k.c_str());
    }
  }
  g.SetClocks(clock, std::move(level_clocks), std::move(stage_clocks));
  if (const auto v = doc.find("next_id"); v != doc.end()) {
    const int64_t next = IntField(*v, name, "", "next_id");
    if (next > 0 && static_cast<uint64_t>(next) > g.NextId())
      g.SetNextId(static_cast<uint64_t>(next));
  }
  return out;
}

GraphFile LoadGraphFile(const std::filesystem::path& path) {
  return ParseGraph(core::ReadFile(path), path.string());
}

SnapshotInfo ParseSnapshotInfo(std::string_view text, const std::string& name) {
  return SnapshotOf(ParseDocument(text, name), name);
}

std::string GraphToJson(const Graph& graph, const std::string& env, const SnapshotInfo& info) {
  const std::vector<std::string>& action_names = env::ActionNames(env);
  std::string out = "{\n";
  out += fmt::format("  \"format\": \"{}\",\n  \"version\": {},\n  \"env\": {},\n", kFormat,
                     kGraphFormatVersion, json(env).dump());
  if (info.iteration >= 0) {
    out += fmt::format("  \"iteration\": {},\n  \"total_timesteps\": {},\n", info.iteration,
                       info.total_timesteps);
  }
  out += fmt::format("  \"episode_clock\": {},\n  \"next_id\": {},\n", graph.EpisodeClock(),
                     graph.NextId());
  json clocks = json::object();
  for (const auto& [level, count] : graph.LevelClocks()) clocks[std::to_string(level)] = count;
  out += "  \"level_clocks\": " + clocks.dump() + ",\n";
  json stages = json::object();
  for (const auto& [stage, count] : graph.StageClocks()) stages[std::to_string(stage)] = count;
  out += "  \"stage_clocks\": " + stages.dump() + ",\n";
  out += "  \"goals\": [";
  for (size_t i = 0; i < graph.Goals().size(); ++i) {
    const GoalNode& g = graph.Goals()[i];
    json node = {{"id", g.id}, {"text", g.text}, {"tokens", TokenNames(g.tokens)}};
    if (g.final_goal) node["final"] = true;
    if (!g.subgoals.empty()) node["subgoals"] = g.subgoals;
    out += (i ? ",\n    " : "\n    ") + node.dump();
  }
  out += graph.Goals().empty() ? "],\n" : "\n  ],\n";
  out += "  \"segments\": [";
  for (size_t i = 0; i < graph.Segments().size(); ++i) {
    const Segment& s = graph.Segments()[i];
    const env::SymbolicState& start = s.steps.front().state;
    std::string line = fmt::format(
        "{{\"id\": {}, \"zeta\": {}, \"level\": {}, \"source\": \"{}\", ", s.id,
        json(s.zeta).dump(), s.level ? std::to_string(*s.level) : "\"any\"", SourceName(s.source));
    if (s.frame == Frame::kTarget)
      line += fmt::format("\"frame\": \"target\", \"anchor\": {}, ", s.anchor);
    line += fmt::format("\"confidence\": {}, ", json(s.confidence).dump());
    // An r̂ still to be estimated is left out, as the file it came from left it out.
    if (s.r_hat != kRHatUnknown) line += fmt::format("\"r_hat\": {}, ", json(s.r_hat).dump());
    line += fmt::format("\"accesses\": {}, \"last_access\": {}, \"created\": {}, ", s.accesses,
                        s.last_access, s.created);
    if (start.carrying_type != 0)
      line += "\"carrying\": " + json(CarryingText(start)).dump() + ", ";
    if (start.num_doors != kLevelDoors && start.num_doors > 0) {
      json doors = json::array();
      for (int d = 0; d < start.num_doors && d < env::kMaxSymbolicDoors; ++d)
        doors.push_back(kDoorStates[std::min<int>(start.door_states[d], 2)]);
      line += "\"doors\": " + doors.dump() + ", ";
    }
    line += "\"steps\": [";
    for (size_t k = 0; k < s.steps.size(); ++k) {
      const Step& st = s.steps[k];
      line += fmt::format("{}[{}, {}, {}, \"{}\"]", k ? ", " : "", st.state.x, st.state.y,
                          st.state.dir, action_names.at(st.action));
    }
    line += "]}";
    out += (i ? ",\n    " : "\n    ") + line;
  }
  out += graph.Segments().empty() ? "]\n}\n" : "\n  ]\n}\n";
  return out;
}

void SaveGraphFile(const std::filesystem::path& path, const Graph& graph, const std::string& env,
                   const SnapshotInfo& info) {
  core::WriteFileAtomic(path, GraphToJson(graph, env, info));
}

namespace {

// "0.40-1.00", or "1.00" when every value is the same.
std::string RangeText(double lo, double hi) {
  return lo == hi ? fmt::format("{:.2f}", lo) : fmt::format("{:.2f}-{:.2f}", lo, hi);
}

// One node per (subgoal, level) in a cluster per subgoal, laid out as a near-square grid: a
// column of hundreds of nodes is what made a run's graph an unreadable 32767 px tall image.
void GroupedSegmentsDot(const Graph& graph, const std::vector<const Segment*>& shown,
                        std::string& out) {
  const auto quote = [](const std::string& s) { return json(s).dump(); };
  // Subgoals in the graph's order (a segment serving an unknown id last), levels ascending with
  // "any level" first.
  std::vector<std::string> zetas;
  for (const GoalNode& g : graph.Goals()) zetas.push_back(g.id);
  for (const Segment* s : shown) {
    if (std::find(zetas.begin(), zetas.end(), s->zeta) == zetas.end()) zetas.push_back(s->zeta);
  }
  for (const std::string& zeta : zetas) {
    std::map<std::optional<uint64_t>, std::vector<const Segment*>> by_level;
    for (const Segment* s : shown) {
      if (s->zeta == zeta) by_level[s->level].push_back(s);
    }
    if (by_level.empty()) continue;
    size_t count = 0;
    for (const auto& [level, segments] : by_level) count += segments.size();
    const bool any = by_level.count(std::nullopt) > 0;
    out += fmt::format(
        "  subgraph {} {{\n    label={};\n    style=rounded;\n    color=grey;\n",
        quote("cluster_" + zeta),
        quote(fmt::format("{}: {} segment(s) on {} level(s){}", zeta, count,
                          by_level.size() - (any ? 1 : 0), any ? " and any level" : "")));
    std::vector<std::string> ids;
    for (const auto& [level, segments] : by_level) {
      const std::string where = level ? std::to_string(*level) : "any";
      std::map<std::string, int> sources;
      double c_lo = 1e300, c_hi = -1e300, r_lo = 1e300, r_hi = -1e300;
      size_t len_lo = SIZE_MAX, len_hi = 0;
      for (const Segment* s : segments) {
        ++sources[SourceName(s->source)];
        c_lo = std::min(c_lo, s->confidence), c_hi = std::max(c_hi, s->confidence);
        r_lo = std::min(r_lo, s->r_hat), r_hi = std::max(r_hi, s->r_hat);
        len_lo = std::min(len_lo, s->steps.size()), len_hi = std::max(len_hi, s->steps.size());
      }
      std::string from;
      for (const auto& [source, n] : sources)
        from += fmt::format("{}{} {}", from.empty() ? "" : ", ", source, n);
      const std::string id = zeta + "@" + where;
      ids.push_back(id);
      const std::string label = fmt::format(
          "level {}: {} segment(s)\n{}\nc {}  r {}  len {}", where, segments.size(), from,
          RangeText(c_lo, c_hi), RangeText(r_lo, r_hi),
          len_lo == len_hi ? std::to_string(len_lo) : fmt::format("{}-{}", len_lo, len_hi));
      out += fmt::format("    {} [shape=box, style=rounded, label={}];\n", quote(id), quote(label));
    }
    // With rankdir=LR a rank is a column: invisible edges i -> i + rows push each node one
    // column right of the one `rows` before it.
    const size_t rows = static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(ids.size()))));
    for (size_t i = 0; i + rows < ids.size(); ++i) {
      out += fmt::format("    {} -> {} [style=invis];\n", quote(ids[i]), quote(ids[i + rows]));
    }
    out += "  }\n";
    // The subgoal points at its cluster; invisible edges keep the grid's first column beside it.
    out += fmt::format("  {} -> {} [lhead={}];\n", quote(zeta), quote(ids[0]),
                       quote("cluster_" + zeta));
    for (size_t i = 1; i < rows && i < ids.size(); ++i) {
      out += fmt::format("  {} -> {} [style=invis];\n", quote(zeta), quote(ids[i]));
    }
  }
}

}  // namespace

std::string GraphToDot(const Graph& graph, const DotOptions& options) {
  const auto quote = [](const std::string& s) { return json(s).dump(); };
  std::string zeta;  // the --subgoal filter as an id
  if (!options.subgoal.empty()) {
    std::vector<std::string> known;
    for (const GoalNode& g : graph.Goals()) {
      if (g.id == options.subgoal || g.text == options.subgoal) zeta = g.id;
      known.push_back(g.id + " \"" + g.text + "\"");
    }
    if (zeta.empty()) {
      throw core::UsageError("no goal or subgoal '" + options.subgoal + "' in the graph (it has " +
                             Join(known) + ")");
    }
  }
  std::vector<const Segment*> shown;
  std::set<uint64_t> levels;
  for (const Segment& s : graph.Segments()) {
    if (s.level) levels.insert(*s.level);
    if (!zeta.empty() && s.zeta != zeta) continue;
    // Segments of any level apply on the level asked for too.
    if (options.level && s.level && *s.level != *options.level) continue;
    shown.push_back(&s);
  }
  if (options.level && !levels.count(*options.level)) {
    std::vector<std::string> some;
    for (uint64_t l : levels) {
      if (some.size() == 10) {
        some.push_back("...");
        break;
      }
      some.push_back(std::to_string(l));
    }
    throw core::UsageError(
        fmt::format("no segment of level {} in the graph (levels with segments: "
                    "{})",
                    *options.level, some.empty() ? "none" : Join(some)));
  }

  std::string out =
      "digraph memory {\n  rankdir=LR;\n  compound=true;\n  node [fontname=\"Helvetica\"];\n";
  for (const GoalNode& g : graph.Goals()) {
    out += fmt::format("  {} [shape={}, label={}];\n", quote(g.id),
                       g.final_goal ? "doubleoctagon" : "box", quote(g.id + ": " + g.text));
  }
  for (const GoalNode& g : graph.Goals()) {
    for (size_t i = 0; i < g.subgoals.size(); ++i) {
      out += fmt::format("  {} -> {} [label=\"{}\"];\n", quote(g.id), quote(g.subgoals[i]), i + 1);
    }
  }
  if (shown.size() > options.max_segment_nodes) {
    GroupedSegmentsDot(graph, shown, out);
  } else {
    for (const Segment* s : shown) {
      const std::string id = fmt::format("s{}", s->id);
      const std::string label =
          fmt::format("{}\\nlevel {} | {}\\nc={:.2f} r={:.2f} len={}", id,
                      s->level ? std::to_string(*s->level) : "any", SourceName(s->source),
                      s->confidence, s->r_hat, s->steps.size());
      out += fmt::format("  \"{}\" [shape=ellipse, label=\"{}\"];\n  {} -> \"{}\";\n", id, label,
                         quote(s->zeta), id);
    }
  }
  out += "}\n";
  return out;
}

std::string GraphSummary(const Graph& graph, const std::string& env) {
  std::string out = fmt::format(
      "memory graph for {}: {} goal(s) and subgoal(s), {} segment(s), "
      "episode clock {}\n",
      env, graph.Goals().size(), graph.Segments().size(), graph.EpisodeClock());
  for (const GoalNode& g : graph.Goals()) {
    out += fmt::format("  {} {:<4} \"{}\" [{}]", g.final_goal ? "goal   " : "subgoal", g.id, g.text,
                       Join(TokenNames(g.tokens)));
    if (!g.subgoals.empty()) out += " plan: " + Join(g.subgoals);
    out += "\n";
  }
  std::map<std::string, int> by_source;
  std::map<std::string, int> by_zeta;
  std::set<std::string> levels;
  for (const Segment& s : graph.Segments()) {
    ++by_source[SourceName(s.source)];
    ++by_zeta[s.zeta];
    levels.insert(s.level ? std::to_string(*s.level) : "any");
  }
  out += "segments by source:";
  for (const auto& [k, v] : by_source) out += fmt::format(" {} {}", k, v);
  out += "\nsegments by (sub)goal:";
  for (const auto& [k, v] : by_zeta) out += fmt::format(" {} {}", k, v);
  out += fmt::format("\nlevels with segments: {}\n", levels.size());
  out += "   id  zeta  level  frame     source       c     r_hat  len  accesses  last_access\n";
  for (const Segment& s : graph.Segments()) {
    const std::string frame =
        s.frame == Frame::kTarget ? fmt::format("stage {}", s.anchor) : std::string("level");
    out += fmt::format("{:>5}  {:<4}  {:>5}  {:<8}  {:<11}  {:.2f}  {:.3f}  {:>4}  {:>8}  {:>11}\n",
                       s.id, s.zeta, s.level ? std::to_string(*s.level) : "any", frame,
                       SourceName(s.source), s.confidence, s.r_hat, s.steps.size(), s.accesses,
                       s.last_access);
  }
  return out;
}

}  // namespace mira::memory
