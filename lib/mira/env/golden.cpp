#include "mira/env/golden.h"

#include <fmt/format.h>

#include <array>
#include <climits>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>

#include "mira/core/base64.h"
#include "mira/core/error.h"
#include "mira/core/hash.h"
#include "mira/core/json_depth.h"
#include "mira/env/frozenlake.h"
#include "mira/env/minigrid.h"
#include "mira/env/render.h"

namespace mira::env {
namespace {

using nlohmann::json;

// A record that does not have the documented shape.
struct BadRecord : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Collects the mismatches of one episode (all fields of the first failing step).
class EpisodeCheck {
 public:
  EpisodeCheck(ReplayReport& report, int index, std::string id)
      : report_(report), index_(index), id_(std::move(id)) {}

  bool Ok() const { return mismatches_ == 0; }
  void Expect(bool equal, int step, const std::string& field, const std::string& expected,
              const std::string& got) {
    if (equal) return;
    ++mismatches_;
    if (static_cast<int>(report_.first_mismatches.size()) < kMaxReportedMismatches &&
        mismatches_ <= 8) {
      report_.first_mismatches.push_back({index_, id_, step, field, expected, got});
    }
  }
  void Finish() { (Ok() ? report_.passed : report_.failed) += 1; }

 private:
  ReplayReport& report_;
  int index_;
  std::string id_;
  int mismatches_ = 0;
};

// An integer field in [lo, hi] (nlohmann's get<int>() of 1e300 is undefined behaviour).
int Int(const json& j, int lo = INT_MIN, int hi = INT_MAX) {
  const std::optional<int64_t> v = core::JsonInteger(j, lo, hi);
  if (!v) throw BadRecord(fmt::format("expected an integer in [{}, {}], got {}", lo, hi, j.dump()));
  return static_cast<int>(*v);
}

const json& Field(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key))
    throw BadRecord(std::string("missing field '") + key + "'");
  return j.at(key);
}

std::string Str(bool b) { return b ? "true" : "false"; }
std::string Str(double d) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.17g", d);
  return buffer;
}

std::string CellText(const Cell& c) { return fmt::format("[{},{},{}]", c.type, c.colour, c.state); }

Cell CellFrom(const json& j) {
  if (!j.is_array() || j.size() != 3) throw BadRecord("a cell must be [type, colour, state]");
  const auto byte = [&](int i) { return static_cast<uint8_t>(Int(j[i], 0, 255)); };
  return Cell{byte(0), byte(1), byte(2), 0};
}

// MiniGrid's carrying record: null or {"type", "color", "encoding"}.
json CarryingJson(const Cell& c) {
  if (c.type == kEmpty) return nullptr;
  return json{{"type", TypeName(c.type)},
              {"color", ColourName(c.colour)},
              {"encoding", {c.type, c.colour, c.state}}};
}

// The registry params and task a Gymnasium id maps to.
void ParamsFor(const std::string& env_id, EnvParams& params, Task& task) {
  int a = 0;
  int b = 0;
  if (std::sscanf(env_id.c_str(), "MiniGrid-DoorKey-%dx%d-v0", &a, &b) == 2) {
    params.name = "doorkey";
    params.size = a;
    task = Task::kDoorKey;
  } else if (std::sscanf(env_id.c_str(), "MiniGrid-LavaCrossingS%dN%d-v0", &a, &b) == 2) {
    params.name = "lavacrossing";
    params.size = a;
    params.rivers = b;
    task = Task::kLavaCrossing;
  } else if (std::sscanf(env_id.c_str(), "MiniGrid-RedBlueDoors-%dx%d-v0", &a, &b) == 2) {
    params.name = "redbluedoors";
    params.size = a;
    task = Task::kRedBlueDoors;
  } else if (env_id.rfind("BabyAI-GoToRedBall", 0) == 0) {
    params.name = "redball";
    if (env_id == "BabyAI-GoToRedBallNoDists-v0") params.num_distractors = 0;
    if (env_id == "BabyAI-GoToRedBallGrey-v0") params.grey = true;
    task = Task::kGoToRedBall;
  } else {
    throw BadRecord("unsupported env_id '" + env_id + "'");
  }
}

Pos PosFrom(const json& j) {
  if (!j.is_array() || j.size() != 2) throw BadRecord("a position must be [x, y]");
  return {Int(j[0]), Int(j[1])};
}

void CompareImage(EpisodeCheck& check, int step, const json& expected, const uint8_t* obs) {
  if (!expected.is_array() || expected.size() != kViewSize) throw BadRecord("image must be 7x7x3");
  for (int vx = 0; vx < kViewSize; ++vx) {
    for (int vy = 0; vy < kViewSize; ++vy) {
      const Cell want = CellFrom(expected.at(vx).at(vy));
      const uint8_t* got = obs + 3 * (vx * kViewSize + vy);
      const Cell have{got[0], got[1], got[2], 0};
      if (!want.SameEncoding(have)) {
        check.Expect(false, step, "image[" + std::to_string(vx) + "][" + std::to_string(vy) + "]",
                     CellText(want), CellText(have));
        return;  // one cell is enough to locate the problem
      }
    }
  }
}

void CompareRgb(EpisodeCheck& check, ReplayReport& report, int step, const json& expected,
                const MiniGridEnv& env) {
  const std::vector<uint8_t> want = core::DecodeBase64(expected.get<std::string>());
  std::array<uint8_t, kRgbObsSize> got;
  env.WriteObs(ObsMode::kRgb, got.data());
  ++report.rgb_frames;
  if (want.size() != got.size()) {
    check.Expect(false, step, "rgb", std::to_string(want.size()) + " bytes",
                 std::to_string(got.size()) + " bytes");
    return;
  }
  int differing = 0;
  int first = -1;
  for (int i = 0; i < kRgbObsSize; ++i) {
    if (want[i] != got[i]) {
      if (first < 0) first = i;
      ++differing;
    }
  }
  if (differing > 0) {
    const int pixel = first / 3;
    const std::string where = "row " + std::to_string(pixel / kRgbSide) + " col " +
                              std::to_string(pixel % kRgbSide) + " channel " +
                              std::to_string(first % 3);
    check.Expect(false, step, "rgb", where + " = " + std::to_string(want[first]),
                 std::to_string(got[first]) + " (" + std::to_string(differing) + " bytes differ)");
  }
}

// grid_changes as the recorder writes them: [x, y, type, colour, state], sorted by x then y.
json GridChanges(const GridCore& before, const GridCore& after) {
  json changes = json::array();
  for (int x = 0; x < after.width; ++x) {
    for (int y = 0; y < after.height; ++y) {
      const Cell& a = before.At(x, y);
      const Cell& b = after.At(x, y);
      if (!a.SameEncoding(b)) changes.push_back({x, y, b.type, b.colour, b.state});
    }
  }
  return changes;
}

json GridJson(const GridCore& g) {
  json grid = json::array();
  for (int x = 0; x < g.width; ++x) {
    json column = json::array();
    for (int y = 0; y < g.height; ++y) {
      const Cell& c = g.At(x, y);
      column.push_back({c.type, c.colour, c.state});
    }
    grid.push_back(std::move(column));
  }
  return grid;
}

void ReplayMiniGridEpisode(const json& r, int index, ReplayReport& report) {
  const std::string id = Field(r, "episode_id").get<std::string>();
  EpisodeCheck check(report, index, id);
  EnvParams params;
  Task task = Task::kDoorKey;
  ParamsFor(Field(r, "env_id").get<std::string>(), params, task);
  const json& kwargs = Field(r, "make_kwargs");
  if (kwargs.contains("max_steps")) params.max_steps = Int(kwargs.at("max_steps"));
  MiniGridEnv env(params);

  MiniGridState state;
  state.task = task;
  state.width = Int(Field(r, "width"), 1, kMaxGridSide);
  state.height = Int(Field(r, "height"), 1, kMaxGridSide);
  const json& grid = Field(r, "grid");
  if (!grid.is_array() || static_cast<int>(grid.size()) != state.width) {
    throw BadRecord("grid must have width columns");
  }
  state.cells.assign(static_cast<size_t>(state.width) * state.height, kEmptyCell);
  for (int x = 0; x < state.width; ++x) {
    if (static_cast<int>(grid[x].size()) != state.height) throw BadRecord("grid column size");
    for (int y = 0; y < state.height; ++y) state.At(x, y) = CellFrom(grid[x][y]);
  }
  state.agent_pos = PosFrom(Field(r, "agent_pos"));
  state.agent_dir = Int(Field(r, "agent_dir"));
  const json& carrying = Field(r, "carrying");
  if (!carrying.is_null()) state.carrying = CellFrom(Field(carrying, "encoding"));
  state.mission = Field(r, "mission").get<std::string>();
  state.max_steps = Int(Field(r, "max_steps"));
  state.step_count = Int(Field(r, "step_count"));
  const json& extra = Field(r, "extra");
  if (task == Task::kRedBlueDoors) {
    state.red_door_pos = PosFrom(Field(extra, "red_door_pos"));
    state.blue_door_pos = PosFrom(Field(extra, "blue_door_pos"));
  }
  if (task == Task::kGoToRedBall) {
    for (const json& p : Field(extra, "goto_targets")) state.goto_targets.push_back(PosFrom(p));
  }
  try {
    env.LoadState(state);
  } catch (const std::invalid_argument& e) {
    throw BadRecord(e.what());
  }

  // The initial picture and observation.
  if (r.contains("ascii")) {
    std::string want;
    for (const json& row : r.at("ascii")) want += row.get<std::string>() + "\n";
    const std::string got = env.Ascii();
    check.Expect(want == got, 0, "ascii", want, got);
  }
  std::array<uint8_t, kSymbolicObsSize> obs;
  const json& initial = Field(r, "initial_obs");
  env.WriteSymbolicObs(obs.data());
  CompareImage(check, 0, Field(initial, "image"), obs.data());
  check.Expect(Int(Field(initial, "direction")) == env.Direction(), 0, "direction",
               Field(initial, "direction").dump(), std::to_string(env.Direction()));
  check.Expect(Field(initial, "mission").get<std::string>() == env.Mission(), 0, "mission",
               Field(initial, "mission").get<std::string>(), env.Mission());
  if (initial.contains("rgb")) CompareRgb(check, report, 0, initial.at("rgb"), env);

  double total = 0.0;
  int num_steps = 0;
  for (const json& s : Field(r, "steps")) {
    if (!check.Ok()) break;  // after a mismatch the states diverge: report the first step only
    const int t = Int(Field(s, "t"));
    if (env.Done()) {
      check.Expect(false, t, "steps", "another step", "episode already ended");
      break;
    }
    const GridCore before = env.Core();
    const StepResult result = env.Step(Int(Field(s, "action"), 0, kNumMiniGridActions - 1));
    ++report.steps;
    ++num_steps;
    total += result.reward;
    const double reward = Field(s, "reward").get<double>();
    check.Expect(reward == result.reward, t, "reward", Str(reward), Str(result.reward));
    const bool terminated = Field(s, "terminated").get<bool>();
    check.Expect(terminated == result.terminated, t, "terminated", Str(terminated),
                 Str(result.terminated));
    const bool truncated = Field(s, "truncated").get<bool>();
    check.Expect(truncated == result.truncated, t, "truncated", Str(truncated),
                 Str(result.truncated));
    env.WriteSymbolicObs(obs.data());
    CompareImage(check, t, Field(s, "image"), obs.data());
    check.Expect(Int(Field(s, "direction")) == env.Direction(), t, "direction",
                 Field(s, "direction").dump(), std::to_string(env.Direction()));
    const Pos pos = env.AgentPos();
    const json got_pos = {pos.x, pos.y};
    check.Expect(Field(s, "agent_pos") == got_pos, t, "agent_pos", Field(s, "agent_pos").dump(),
                 got_pos.dump());
    check.Expect(Int(Field(s, "agent_dir")) == env.Core().dir, t, "agent_dir",
                 Field(s, "agent_dir").dump(), std::to_string(env.Core().dir));
    const json got_carrying = CarryingJson(env.Carrying());
    check.Expect(Field(s, "carrying") == got_carrying, t, "carrying", Field(s, "carrying").dump(),
                 got_carrying.dump());
    check.Expect(Int(Field(s, "step_count")) == env.StepCount(), t, "step_count",
                 Field(s, "step_count").dump(), std::to_string(env.StepCount()));
    const json changes = GridChanges(before, env.Core());
    check.Expect(Field(s, "grid_changes") == changes, t, "grid_changes",
                 Field(s, "grid_changes").dump(), changes.dump());
    if (s.contains("rgb")) CompareRgb(check, report, t, s.at("rgb"), env);
  }
  if (check.Ok()) {
    const json final_grid = GridJson(env.Core());
    check.Expect(Field(r, "final_grid") == final_grid, num_steps, "final_grid",
                 Field(r, "final_grid").dump(), final_grid.dump());
    check.Expect(Int(Field(r, "num_steps")) == num_steps, num_steps, "num_steps",
                 Field(r, "num_steps").dump(), std::to_string(num_steps));
    check.Expect(Field(r, "return").get<double>() == total, num_steps, "return",
                 Str(Field(r, "return").get<double>()), Str(total));
  }
  check.Finish();
}

// P[state][action] lists of (prob, next, reward, terminated), as the reference file stores them.
using LakeTable = std::vector<std::vector<std::vector<FrozenLakeOutcome>>>;

LakeTable LakeTableFrom(const json& variant) {
  LakeTable table;
  for (const json& state : Field(variant, "P")) {
    auto& actions = table.emplace_back();
    for (const json& outcomes : state) {
      auto& list = actions.emplace_back();
      for (const json& o : outcomes) {
        if (!o.is_array() || o.size() != 4) throw BadRecord("P entries are [p, next, r, done]");
        list.push_back({o[0].get<double>(), Int(o[1]), o[2].get<double>(), o[3].get<bool>()});
      }
    }
  }
  return table;
}

LakeTable LakeTableOf(const FrozenLakeEnv& env) {
  LakeTable table(env.NumStates());
  for (int s = 0; s < env.NumStates(); ++s) {
    for (int a = 0; a < kNumFrozenLakeActions; ++a) {
      const auto outcomes = env.Transitions(s, a);
      table[s].emplace_back(outcomes.begin(), outcomes.end());
    }
  }
  return table;
}

std::string OutcomeText(const FrozenLakeOutcome& o) {
  return "[" + Str(o.prob) + ", " + std::to_string(o.next_state) + ", " + Str(o.reward) + ", " +
         Str(o.terminated) + "]";
}

FrozenLakeEnv MakeLake(int side, bool slippery, int max_steps) {
  EnvParams p;
  p.name = "frozenlake";
  p.size = side;
  p.slippery = slippery;
  p.max_steps = max_steps;
  return FrozenLakeEnv(p);
}

void CheckLakeTables(const json& doc, ReplayReport& report) {
  int index = 0;
  for (const char* variant : {"slippery", "deterministic"}) {
    EpisodeCheck check(report, index++, variant);
    const json& v = Field(doc, variant);
    const int side = Int(Field(v, "nrow"));
    const FrozenLakeEnv env = MakeLake(side, std::string_view(variant) == "slippery", 0);
    const LakeTable want = LakeTableFrom(v);
    const LakeTable got = LakeTableOf(env);
    check.Expect(want.size() == got.size(), 0, "P", std::to_string(want.size()) + " states",
                 std::to_string(got.size()) + " states");
    for (size_t s = 0; s < want.size() && s < got.size() && check.Ok(); ++s) {
      for (size_t a = 0; a < want[s].size() && check.Ok(); ++a) {
        std::string want_text;
        std::string got_text;
        for (const auto& o : want[s][a]) want_text += OutcomeText(o);
        if (a < got[s].size()) {
          for (const auto& o : got[s][a]) got_text += OutcomeText(o);
        }
        check.Expect(a < got[s].size() && want[s][a] == got[s][a], 0,
                     "P[" + std::to_string(s) + "][" + std::to_string(a) + "]", want_text,
                     got_text);
      }
    }
    check.Finish();
  }
}

void ReplayLakeEpisode(const json& r, int index, ReplayReport& report,
                       const std::filesystem::path& folder) {
  EpisodeCheck check(report, index, Field(r, "episode_id").get<std::string>());
  const bool slippery = Field(r, "is_slippery").get<bool>();
  const int max_steps = Int(Field(r, "max_episode_steps"));
  const int side = Int(Field(r, "nrow"));
  FrozenLakeEnv env = MakeLake(side, slippery, max_steps);
  env.Reset(0);
  const auto map = FrozenLakeMap(side);
  const json& desc = Field(r, "desc");
  for (int row = 0; row < side; ++row) {
    check.Expect(desc.at(row).get<std::string>() == map[row], 0,
                 "desc[" + std::to_string(row) + "]", desc.at(row).get<std::string>(), map[row]);
  }
  check.Expect(Int(Field(r, "initial_state")) == env.State(), 0, "initial_state",
               Field(r, "initial_state").dump(), std::to_string(env.State()));

  // Slippery outcomes come from Gymnasium's RNG: check them against the reference table's
  // support and continue from the recorded state.
  LakeTable support;
  if (slippery) {
    const std::filesystem::path table_file = folder / "FrozenLake-v1-8x8-P.json";
    if (side == 8 && std::filesystem::exists(table_file)) {
      std::ifstream in(table_file);
      support = LakeTableFrom(Field(json::parse(in), "slippery"));
    } else {
      support = LakeTableOf(env);
    }
  }
  double total = 0.0;
  int num_steps = 0;
  for (const json& s : Field(r, "steps")) {
    if (!check.Ok()) break;
    const int t = Int(Field(s, "t"));
    if (env.Done()) {
      check.Expect(false, t, "steps", "another step", "episode already ended");
      break;
    }
    const int action = Int(Field(s, "action"), 0, kNumFrozenLakeActions - 1);
    const int from = env.State();
    const FrozenLakeOutcome want{Field(s, "prob").get<double>(), Int(Field(s, "obs")),
                                 Field(s, "reward").get<double>(),
                                 Field(s, "terminated").get<bool>()};
    const bool truncated = Field(s, "truncated").get<bool>();
    ++report.steps;
    ++num_steps;
    total += want.reward;
    if (slippery) {
      bool found = false;
      std::string listed;
      if (from < static_cast<int>(support.size()) && action >= 0 &&
          action < static_cast<int>(support[from].size())) {
        for (const auto& o : support[from][action]) {
          found = found || o == want;
          listed += OutcomeText(o);
        }
      }
      check.Expect(found, t, "transition", OutcomeText(want), "not in P[s][a] = " + listed);
      check.Expect(truncated == (t >= max_steps), t, "truncated", Str(truncated),
                   Str(t >= max_steps));
      if (want.next_state >= 0 && want.next_state < env.NumStates()) {
        env.SetState(want.next_state, t);
      }
      continue;
    }
    const StepResult result = env.Step(action);
    const FrozenLakeOutcome got{env.LastProb(), env.State(), result.reward, result.terminated};
    check.Expect(want.next_state == got.next_state, t, "obs", std::to_string(want.next_state),
                 std::to_string(got.next_state));
    check.Expect(want.reward == got.reward, t, "reward", Str(want.reward), Str(got.reward));
    check.Expect(want.terminated == got.terminated, t, "terminated", Str(want.terminated),
                 Str(got.terminated));
    check.Expect(truncated == result.truncated, t, "truncated", Str(truncated),
                 Str(result.truncated));
    check.Expect(want.prob == got.prob, t, "prob", Str(want.prob), Str(got.prob));
  }
  if (check.Ok()) {
    check.Expect(Int(Field(r, "num_steps")) == num_steps, num_steps, "num_steps",
                 Field(r, "num_steps").dump(), std::to_string(num_steps));
    check.Expect(Field(r, "return").get<double>() == total, num_steps, "return",
                 Str(Field(r, "return").get<double>()), Str(total));
  }
  check.Finish();
}

void CheckTiles(const json& doc, ReplayReport& report) {
  int index = 0;
  std::array<uint8_t, kTilePixels * kTilePixels * 3> tile8;
  std::array<uint8_t, 24 * 24 * 3> tile24;
  for (const json& t : Field(doc, "tiles")) {
    const json& enc = Field(t, "encoding");
    const Cell c = enc.is_null() ? kEmptyCell : CellFrom(enc);
    const int dir = Field(t, "agent_dir").is_null() ? -1 : Int(Field(t, "agent_dir"));
    const bool highlight = Field(t, "highlight").get<bool>();
    const std::string name =
        CellText(c) + " dir " + std::to_string(dir) + (highlight ? " highlighted" : "");
    EpisodeCheck check(report, index++, name);
    const bool drawn =
        RenderTile(c.type, c.colour, c.state, dir, highlight, tile8.data()) &&
        RenderTileSupersampled(c.type, c.colour, c.state, dir, highlight, tile24.data());
    check.Expect(drawn, 0, "tile", "a tile", "RenderTile refused the encoding");
    if (drawn) {
      const auto want8 = core::DecodeBase64(Field(t, "tile8").get<std::string>());
      const auto want24 = core::DecodeBase64(Field(t, "super24").get<std::string>());
      check.Expect(std::equal(want8.begin(), want8.end(), tile8.begin(), tile8.end()), 0, "tile8",
                   "reference tile", "different pixels");
      check.Expect(std::equal(want24.begin(), want24.end(), tile24.begin(), tile24.end()), 0,
                   "super24", "reference picture", "different pixels");
    }
    check.Finish();
  }
}

// MANIFEST.json: every listed file is beside it with the recorded size and SHA-256.
void CheckManifest(const json& doc, const std::filesystem::path& folder, ReplayReport& report) {
  int index = 0;
  for (const auto& [name, entry] : Field(doc, "files").items()) {
    // Files beside the manifest only: a path could name anything (/dev/zero never ends).
    if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos) {
      throw BadRecord("\"" + name + "\" is not a file name beside the manifest");
    }
    EpisodeCheck check(report, index++, name);
    std::ifstream in(folder / name, std::ios::binary);
    check.Expect(static_cast<bool>(in), 0, "file", "present", "missing");
    if (in) {
      std::stringstream data;
      data << in.rdbuf();
      const std::string bytes = data.str();
      const auto want_size = core::JsonInteger(Field(entry, "bytes"), 0);
      if (!want_size) throw BadRecord("\"bytes\" must be a size");
      check.Expect(bytes.size() == static_cast<uint64_t>(*want_size), 0, "bytes",
                   std::to_string(*want_size), std::to_string(bytes.size()));
      const std::string want_hash = Field(entry, "sha256").get<std::string>();
      const std::string hash = core::Sha256Hex(bytes);
      check.Expect(hash == want_hash, 0, "sha256", want_hash, hash);
    }
    check.Finish();
  }
}

[[noreturn]] void Throw(const std::string& path, int line, const std::string& why) {
  throw core::RuntimeError(line > 0 ? fmt::format("{}:{}: {}", path, line, why)
                                    : fmt::format("{}: {}", path, why));
}

}  // namespace

ReplayReport ReplayGoldenFile(const std::string& path) {
  ReplayReport report;
  report.file = path;
  std::ifstream in(path, std::ios::binary);
  if (!in) Throw(path, 0, "cannot open the golden file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) Throw(path, 0, "cannot read the golden file");
  const std::string text = buffer.str();
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();

  // Whole-file JSON documents: the FrozenLake tables and the tile set.
  const size_t first_newline = text.find('\n');
  const bool single_document =
      first_newline == std::string::npos ||
      text.find_first_not_of(" \t\r\n", first_newline) == std::string::npos ||
      !json::accept(std::string_view(text).substr(0, first_newline));
  if (single_document && json::accept(text)) {
    const json doc = json::parse(text);
    const std::string format =
        doc.is_object() && doc.contains("format") && doc["format"].is_string()
            ? doc["format"].get<std::string>()
            : "";
    try {
      if (format == "minigrid-golden-v1-frozenlake-P") {
        report.kind = "frozenlake-table";
        CheckLakeTables(doc, report);
        return report;
      }
      if (format == "minigrid-golden-v1-tiles") {
        report.kind = "tiles";
        CheckTiles(doc, report);
        return report;
      }
      if (format == "minigrid-golden-v1" && doc.contains("files")) {
        report.kind = "manifest";
        CheckManifest(doc, folder, report);
        return report;
      }
    } catch (const std::exception& e) {
      Throw(path, 0, std::string("malformed document: ") + e.what());
    }
    if (format != "minigrid-golden-v1") Throw(path, 0, "unknown golden format '" + format + "'");
  }

  // JSON Lines: one episode per line.
  std::istringstream lines(text);
  std::string line;
  int line_number = 0;
  int episode = 0;
  while (std::getline(lines, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json record;
    try {
      record = json::parse(line);
    } catch (const json::exception& e) {
      Throw(path, line_number, std::string("not valid JSON: ") + e.what());
    }
    try {
      if (Field(record, "format").get<std::string>() != "minigrid-golden-v1") {
        throw BadRecord("format must be minigrid-golden-v1");
      }
      const std::string env_id = Field(record, "env_id").get<std::string>();
      if (env_id == "FrozenLake-v1") {
        if (report.kind.empty()) report.kind = "frozenlake";
        ReplayLakeEpisode(record, episode, report, folder);
      } else {
        if (report.kind.empty()) report.kind = "minigrid";
        ReplayMiniGridEpisode(record, episode, report);
      }
    } catch (const core::RuntimeError& e) {
      Throw(path, line_number, e.what());
    } catch (const std::invalid_argument& e) {
      // An env parameter or state the simulators refuse (env::ParamError among them).
      Throw(path, line_number, std::string("malformed record: ") + e.what());
    } catch (const BadRecord& e) {
      Throw(path, line_number, std::string("malformed record: ") + e.what());
    } catch (const json::exception& e) {
      Throw(path, line_number, std::string("malformed record: ") + e.what());
    }
    ++episode;
  }
  if (episode == 0) Throw(path, 0, "no golden records in the file");
  return report;
}

}  // namespace mira::env
