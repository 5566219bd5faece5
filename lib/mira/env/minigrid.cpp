#include "mira/env/minigrid.h"

#include <fmt/format.h>

#include <cstring>
#include <stdexcept>
#include <string>

#include "mira/core/check.h"
#include "mira/core/rng.h"
#include "mira/env/declarations.h"
#include "mira/env/minigrid_levels.h"
#include "mira/env/render.h"

namespace mira::env {
namespace {

constexpr int kViewCells = kViewSize * kViewSize;
constexpr int kAgentVx = kViewSize / 2;  // 3
constexpr int kAgentVy = kViewSize - 1;  // 6

// Flat-index offset from the agent of the world cell at view (vx, vy), per direction, stored
// [dir][vy * 7 + vx]: world = agent + f * (6 - vy) + r * (vx - 3), r = (-f.y, f.x) (spec 5.1).
constexpr std::array<std::array<int16_t, kViewCells>, 4> MakeViewOffsets() {
  std::array<std::array<int16_t, kViewCells>, 4> table{};
  for (int dir = 0; dir < 4; ++dir) {
    const int fx = kDirVec[dir].x;
    const int fy = kDirVec[dir].y;
    const int rx = -fy;
    const int ry = fx;
    for (int vy = 0; vy < kViewSize; ++vy) {
      for (int vx = 0; vx < kViewSize; ++vx) {
        const int dx = fx * (kAgentVy - vy) + rx * (vx - kAgentVx);
        const int dy = fy * (kAgentVy - vy) + ry * (vx - kAgentVx);
        table[dir][vy * kViewSize + vx] = static_cast<int16_t>(dy * kGridStride + dx);
      }
    }
  }
  return table;
}
constexpr auto kViewOffsets = MakeViewOffsets();

// Walls and closed or locked doors block sight; everything else (empty included) lets it through.
inline bool SeeBehind(const Cell& c) {
  return c.type != kWall && !(c.type == kDoor && c.state != kOpen);
}

// Empty cells, open doors, goals, lava and floor let the agent in.
inline bool CanOverlap(const Cell& c) {
  constexpr uint32_t kOverlap = (1u << kEmpty) | (1u << kFloor) | (1u << kGoal) | (1u << kLava);
  return ((kOverlap >> c.type) & 1u) != 0 || (c.type == kDoor && c.state == kOpen);
}

inline bool CanPickUp(const Cell& c) { return c.type == kKey || c.type == kBall || c.type == kBox; }

inline uint32_t PackCell(const Cell& c) {
  uint32_t v;
  std::memcpy(&v, &c, sizeof(v));
  return v;
}

constexpr char kColourInitial[kNumColours] = {'R', 'G', 'B', 'P', 'Y', 'G'};

Task TaskFor(const std::string& name) {
  if (name == "doorkey") return Task::kDoorKey;
  if (name == "lavacrossing") return Task::kLavaCrossing;
  if (name == "redbluedoors") return Task::kRedBlueDoors;
  if (name == "redball") return Task::kGoToRedBall;
  if (name == "distracted_doorkey") return Task::kDistractedDoorKey;
  throw ParamError("name", "'" + name + "' is not a MiniGrid env");
}

const char* NameOf(Task task) {
  switch (task) {
    case Task::kDoorKey: return "doorkey";
    case Task::kLavaCrossing: return "lavacrossing";
    case Task::kRedBlueDoors: return "redbluedoors";
    case Task::kGoToRedBall: return "redball";
    case Task::kDistractedDoorKey: return "distracted_doorkey";
  }
  MIRA_CHECK(false, "unknown MiniGrid task");
}

EnvParams ParamsOf(Task task) {
  EnvParams p;
  p.name = NameOf(task);
  return p;
}

bool ValidEncoding(const Cell& c) {
  if (c.type < kEmpty || c.type > kLava) return false;
  if (c.colour >= kNumColours) return false;
  if (c.type == kDoor) return c.state <= kLocked;
  return c.state == 0;
}

}  // namespace

const char* ColourName(int colour) {
  static constexpr const char* kNames[kNumColours] = {"red",    "green",  "blue",
                                                      "purple", "yellow", "grey"};
  return colour >= 0 && colour < kNumColours ? kNames[colour] : "?";
}

const char* TypeName(int type) {
  static constexpr const char* kNames[] = {"unseen", "empty", "wall", "floor", "door", "key",
                                           "ball",   "box",   "goal", "lava",  "agent"};
  return type >= 0 && type <= kAgent ? kNames[type] : "?";
}

void GridCore::Clear(int grid_width, int grid_height) {
  MIRA_CHECK(grid_width >= 1 && grid_height >= 1 && grid_width <= kMaxGridSide &&
                 grid_height <= kMaxGridSide,
             "grid size out of range");
  // Only the previous and the new grid area can hold anything but walls.
  const int clear_w = std::max(width, grid_width);
  const int clear_h = std::max(height, grid_height);
  for (int y = 0; y < clear_h; ++y) {
    for (int x = 0; x < clear_w; ++x) {
      At(x, y) = (x < grid_width && y < grid_height) ? kEmptyCell : kGreyWall;
    }
  }
  width = grid_width;
  height = grid_height;
  agent = Index(0, 0);
  dir = 0;
  carrying = kEmptyCell;
  step_count = 0;
  done = false;
  red_door = blue_door = kNoPos;
  num_targets = 0;
  target_pos.fill(kNoPos);
  tracked_pos.fill(kNoPos);
}

void GridCore::WallRect(int x, int y, int w, int h) {
  for (int i = x; i < x + w; ++i) {
    At(i, y) = kGreyWall;
    At(i, y + h - 1) = kGreyWall;
  }
  for (int j = y; j < y + h; ++j) {
    At(x, j) = kGreyWall;
    At(x + w - 1, j) = kGreyWall;
  }
}

uint32_t VisibilityRow(uint32_t vis, uint32_t transparent) {
  constexpr uint32_t kRow = 0x7f;
  // Sweep 1, left to right: light passes from each visible transparent cell to its right
  // neighbour, and marks spread along the row. `lit1` = visible and transparent after it
  // (a Kogge-Stone fill of vis & transparent through transparent cells).
  uint32_t lit1 = vis & transparent;
  uint32_t pass = transparent;
  lit1 |= pass & (lit1 << 1);
  pass &= pass << 1;
  lit1 |= pass & (lit1 << 2);
  pass &= pass << 2;
  lit1 |= pass & (lit1 << 4);
  lit1 &= kRow;
  const uint32_t vis1 = (vis | (lit1 << 1)) & kRow;
  // Sweep 2, right to left, starting from sweep 1's result.
  uint32_t lit2 = vis1 & transparent;
  pass = transparent;
  lit2 |= pass & (lit2 >> 1);
  pass &= pass >> 1;
  lit2 |= pass & (lit2 >> 2);
  pass &= pass >> 2;
  lit2 |= pass & (lit2 >> 4);
  lit2 &= kRow;
  const uint32_t vis2 = vis1 | (lit2 >> 1);
  // Marks on the row above: sweep 1 from vx 0..5 marks vx and vx+1; sweep 2 from vx 6..1
  // marks vx and vx-1.
  const uint32_t from1 = lit1 & 0x3f;
  const uint32_t from2 = lit2 & 0x7e;
  const uint32_t up = (from1 | (from1 << 1) | from2 | (from2 >> 1)) & kRow;
  return vis2 | (up << 8);
}

MiniGridEnv::MiniGridEnv(const EnvParams& params)
    : params_(ResolveParams(params)), task_(TaskFor(params_.name)) {
  Reset(0);
}

void MiniGridEnv::Reset(uint64_t level_seed) {
  core::Rng rng(core::DeriveSeed(level_seed, "level"));
  const char* mission = "";
  core_.task = task_;
  switch (task_) {
    case Task::kDoorKey: mission = GenerateDoorKey(core_, rng, params_.size); break;
    case Task::kLavaCrossing:
      mission = GenerateLavaCrossing(core_, rng, params_.size, params_.rivers);
      break;
    case Task::kRedBlueDoors: mission = GenerateRedBlueDoors(core_, rng, params_.size); break;
    case Task::kGoToRedBall:
      mission = GenerateGoToRedBall(core_, rng, params_.num_distractors, params_.grey);
      break;
    case Task::kDistractedDoorKey:
      mission = GenerateDistractedDoorKey(core_, rng, params_.size, params_.num_distractors);
      break;
  }
  core_.step_count = 0;
  core_.max_steps = params_.max_steps;
  core_.carrying = kEmptyCell;
  core_.done = false;
  mission_ = mission;
}

StepResult MiniGridEnv::Step(int action) {
  MIRA_CHECK(!core_.done, "Step after the episode ended: call Reset first");
  MIRA_CHECK(action >= 0 && action < kNumMiniGridActions, "MiniGrid action out of range");
  GridCore& g = core_;
  StepResult result;
  ++g.step_count;
  const int front = g.agent + kDirStep[g.dir];
  Cell& fwd = g.cells[front];

  // RedBlueDoors compares the doors' open flags before and after the step.
  bool red_open_before = false;
  bool blue_open_before = false;
  if (g.task == Task::kRedBlueDoors) {
    red_open_before = g.cells[g.red_door].state == kOpen;
    blue_open_before = g.cells[g.blue_door].state == kOpen;
  }

  switch (action) {
    case kLeft: g.dir = (g.dir + 3) & 3; break;
    case kRight: g.dir = (g.dir + 1) & 3; break;
    case kForward:
      if (CanOverlap(fwd)) {
        g.agent = front;
        if (fwd.type == kGoal) {
          result.terminated = true;
          result.reward = SuccessReward();
        } else if (fwd.type == kLava) {
          result.terminated = true;
        }
      }
      break;
    case kPickup:
      if (g.carrying.type == kEmpty && CanPickUp(fwd)) {
        g.carrying = fwd;
        if (fwd.tag != 0) g.tracked_pos[fwd.tag - 1] = kNoPos;
        fwd = kEmptyCell;
      }
      break;
    case kDrop:
      if (g.carrying.type != kEmpty && fwd.type == kEmpty) {
        fwd = g.carrying;
        if (fwd.tag != 0) g.tracked_pos[fwd.tag - 1] = front;
        g.carrying = kEmptyCell;
      }
      break;
    case kToggle:
      if (fwd.type == kDoor) {
        if (fwd.state == kLocked) {
          // Only a key of the door's colour unlocks it, and unlocking opens it at once.
          if (g.carrying.type == kKey && g.carrying.colour == fwd.colour) fwd.state = kOpen;
        } else {
          fwd.state = fwd.state == kOpen ? kClosed : kOpen;
        }
      } else if (fwd.type == kBox) {
        fwd = kEmptyCell;  // a box is replaced by its contents, which are always nothing here
      }
      break;
    default: break;  // done: nothing
  }

  if (g.step_count >= g.max_steps) result.truncated = true;

  if (g.task == Task::kRedBlueDoors) {
    const bool red_open_after = g.cells[g.red_door].state == kOpen;
    const bool blue_open_after = g.cells[g.blue_door].state == kOpen;
    if (blue_open_after) {
      result.terminated = true;
      result.reward = red_open_before ? SuccessReward() : 0.0;
    } else if (red_open_after && blue_open_before) {
      result.terminated = true;
      result.reward = 0.0;
    }
  } else if (g.task == Task::kGoToRedBall) {
    // BabyAI re-reads the target positions only after a drop (even a failed one).
    if (action == kDrop) {
      for (int i = 0; i < g.num_targets; ++i) g.target_pos[i] = g.tracked_pos[i];
    }
    const int facing = g.agent + kDirStep[g.dir];
    for (int i = 0; i < g.num_targets; ++i) {
      if (g.target_pos[i] == facing) {
        result.terminated = true;
        result.reward = SuccessReward();
        break;
      }
    }
  }

  g.done = result.terminated || result.truncated;
  return result;
}

void MiniGridEnv::WriteSymbolicObs(uint8_t* out) const {
  const Cell* origin = core_.cells.data() + core_.agent;
  const int16_t* offsets = kViewOffsets[core_.dir].data();
  uint32_t view[kViewCells];
  uint32_t visible_rows[kViewSize] = {};
  // Rows from the agent's (6) to the farthest (0); once no light reaches a row, none reaches
  // the rows beyond it.
  uint32_t incoming = 1u << kAgentVx;
  for (int vy = kAgentVy; vy >= 0 && incoming != 0; --vy) {
    uint32_t transparent = 0;
    for (int vx = 0; vx < kViewSize; ++vx) {
      const Cell& c = origin[offsets[vy * kViewSize + vx]];
      view[vy * kViewSize + vx] = PackCell(c);
      transparent |= static_cast<uint32_t>(SeeBehind(c)) << vx;
    }
    const uint32_t row = VisibilityRow(incoming, transparent);
    visible_rows[vy] = row & 0x7f;
    incoming = vy > 0 ? row >> 8 : 0;
  }
  // image[vx][vy][c]: the 4-byte stores overlap, each next cell overwrites the tag byte.
  for (int vx = 0; vx < kViewSize; ++vx) {
    for (int vy = 0; vy < kViewSize; ++vy) {
      const int i = vx * kViewSize + vy;
      const uint32_t v = ((visible_rows[vy] >> vx) & 1u) ? view[vy * kViewSize + vx] : 0u;
      if (i + 1 < kViewCells) {
        std::memcpy(out + 3 * i, &v, 4);
      } else {
        std::memcpy(out + 3 * i, &v, 3);
      }
    }
  }
  // The agent's own cell shows what it carries (or empty), never what it stands on.
  uint8_t* agent_cell = out + 3 * (kAgentVx * kViewSize + kAgentVy);
  agent_cell[0] = core_.carrying.type;
  agent_cell[1] = core_.carrying.colour;
  agent_cell[2] = core_.carrying.state;
}

void MiniGridEnv::WriteObs(ObsMode mode, uint8_t* out) const {
  switch (mode) {
    case ObsMode::kSymbolic: WriteSymbolicObs(out); return;
    case ObsMode::kRgb: {
      uint8_t symbolic[kSymbolicObsSize];
      WriteSymbolicObs(symbolic);
      RenderAgentView(symbolic, out);
      return;
    }
    case ObsMode::kIndex: break;
  }
  MIRA_CHECK(false, "MiniGrid envs have no index observation");
}

std::string MiniGridAscii(const GridCore& g) {
  static constexpr char kTypeLetter[] = {'?', ' ', 'W', 'F', 'D', 'K', 'A', 'B', 'G', 'V', '?'};
  static constexpr char kDirChar[4] = {'>', 'V', '<', '^'};
  std::string text;
  text.reserve(static_cast<size_t>(g.height) * (2 * g.width + 1));
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) {
      const Cell& c = g.At(x, y);
      if (GridCore::Index(x, y) == g.agent) {
        text.append(2, kDirChar[g.dir]);
      } else if (c.type == kEmpty) {
        text.append("  ");
      } else if (c.type == kDoor) {
        if (c.state == kOpen) {
          text.append("__");
        } else {
          text.push_back(c.state == kLocked ? 'L' : 'D');
          text.push_back(kColourInitial[c.colour % kNumColours]);
        }
      } else {
        text.push_back(c.type <= kAgent ? kTypeLetter[c.type] : '?');
        text.push_back(kColourInitial[c.colour % kNumColours]);
      }
    }
    text.push_back('\n');
  }
  return text;
}

std::string MiniGridEnv::Ascii() const { return MiniGridAscii(core_); }

std::unique_ptr<Env> MiniGridEnv::Clone() const { return std::make_unique<MiniGridEnv>(*this); }

SymbolicState MiniGridEnv::Symbolic() const {
  SymbolicState s;
  const Pos p = core_.AgentPos();
  s.x = p.x;
  s.y = p.y;
  s.dir = core_.dir;
  if (core_.carrying.type != kEmpty) {
    s.carrying_type = core_.carrying.type;
    s.carrying_colour = core_.carrying.colour;
  }
  for (int x = 0; x < core_.width; ++x) {
    for (int y = 0; y < core_.height; ++y) {
      const Cell& c = core_.At(x, y);
      if (c.type != kDoor) continue;
      if (s.num_doors < kMaxSymbolicDoors) s.door_states[s.num_doors] = c.state;
      ++s.num_doors;
    }
  }
  return s;
}

void MiniGridEnv::LoadState(const MiniGridState& s) {
  auto fail = [](const std::string& why) { throw std::invalid_argument("MiniGrid state: " + why); };
  if (s.width < 1 || s.height < 1 || s.width > kMaxGridSide || s.height > kMaxGridSide) {
    fail("grid must be 1..16 x 1..16, got " + std::to_string(s.width) + " x " +
         std::to_string(s.height));
  }
  if (s.cells.size() != static_cast<size_t>(s.width) * s.height) fail("cells must be width*height");
  if (s.agent_pos.x < 0 || s.agent_pos.y < 0 || s.agent_pos.x >= s.width ||
      s.agent_pos.y >= s.height) {
    fail("agent outside the grid");
  }
  if (s.agent_dir < 0 || s.agent_dir > 3) fail("agent_dir must be 0..3");
  if (s.max_steps < 1) fail("max_steps must be positive");
  if (s.step_count < 0) fail("step_count must be >= 0");
  if (static_cast<int>(s.goto_targets.size()) > kMaxTargets) fail("too many goto targets");
  for (const Cell& c : s.cells) {
    if (!ValidEncoding(c)) fail("invalid cell encoding");
  }
  if (s.carrying.type != kEmpty && !CanPickUp(s.carrying))
    fail("carrying must be a key, ball or box");
  if (!CanOverlap(s.At(s.agent_pos.x, s.agent_pos.y))) fail("agent stands on a blocking cell");

  GridCore& g = core_;
  g.Clear(s.width, s.height);
  g.task = s.task;
  bool any_tag = s.carrying.tag != 0;
  for (int y = 0; y < s.height; ++y) {
    for (int x = 0; x < s.width; ++x) {
      g.At(x, y) = s.At(x, y);
      any_tag = any_tag || s.At(x, y).tag != 0;
    }
  }
  g.agent = GridCore::Index(s.agent_pos.x, s.agent_pos.y);
  g.dir = s.agent_dir;
  g.carrying = s.carrying;
  g.step_count = s.step_count;
  g.max_steps = s.max_steps;
  g.done = false;

  auto flat = [&](Pos p) {
    if (p.x == -1 && p.y == -1) return kNoPos;
    if (!g.InGrid(p.x, p.y)) fail("position outside the grid");
    return GridCore::Index(p.x, p.y);
  };
  if (s.task == Task::kRedBlueDoors) {
    g.red_door = flat(s.red_door_pos);
    g.blue_door = flat(s.blue_door_pos);
    if (g.red_door == kNoPos || g.blue_door == kNoPos || g.cells[g.red_door].type != kDoor ||
        g.cells[g.blue_door].type != kDoor) {
      fail("RedBlueDoors needs red_door_pos and blue_door_pos on doors");
    }
  }
  if (s.task == Task::kGoToRedBall) {
    g.num_targets = static_cast<int>(s.goto_targets.size());
    for (int i = 0; i < g.num_targets; ++i) g.target_pos[i] = flat(s.goto_targets[i]);
    if (!any_tag) {
      // Golden traces give only the positions: the objects there are the tracked targets.
      for (int i = 0; i < g.num_targets; ++i) {
        if (g.target_pos[i] == kNoPos) fail("untagged target without a position");
        Cell& c = g.cells[g.target_pos[i]];
        if (!CanPickUp(c)) fail("goto target position holds no object");
        c.tag = static_cast<uint8_t>(i + 1);
        g.tracked_pos[i] = g.target_pos[i];
      }
    } else {
      for (int idx = 0; idx < kGridCells; ++idx) {
        const int tag = g.cells[idx].tag;
        if (tag == 0) continue;
        if (tag > g.num_targets) fail("cell tag beyond the goto targets");
        g.tracked_pos[tag - 1] = idx;
      }
      if (g.carrying.tag > g.num_targets) fail("carried tag beyond the goto targets");
    }
  } else {
    // Tags mean nothing outside GoTo; drop them so equal states compare equal.
    for (Cell& c : g.cells) c.tag = 0;
    g.carrying.tag = 0;
  }
  mission_ = s.mission;
}

MiniGridState MiniGridEnv::ExportState() const {
  const GridCore& g = core_;
  MiniGridState s;
  s.task = g.task;
  s.width = g.width;
  s.height = g.height;
  s.cells.resize(static_cast<size_t>(g.width) * g.height);
  for (int y = 0; y < g.height; ++y) {
    for (int x = 0; x < g.width; ++x) s.At(x, y) = g.At(x, y);
  }
  s.agent_pos = g.AgentPos();
  s.agent_dir = g.dir;
  s.carrying = g.carrying;
  s.mission = mission_;
  s.max_steps = g.max_steps;
  s.step_count = g.step_count;
  auto pos = [](int idx) {
    return idx == kNoPos ? Pos{-1, -1} : Pos{GridCore::X(idx), GridCore::Y(idx)};
  };
  if (g.task == Task::kRedBlueDoors) {
    s.red_door_pos = pos(g.red_door);
    s.blue_door_pos = pos(g.blue_door);
  }
  for (int i = 0; i < g.num_targets; ++i) s.goto_targets.push_back(pos(g.target_pos[i]));
  return s;
}

EnvDescription MiniGridDescription() {
  EnvDescription d;
  d.num_actions = kNumMiniGridActions;
  d.obs_modes = {ObsMode::kSymbolic, ObsMode::kRgb};
  d.action_names = {"left", "right", "forward", "pickup", "drop", "toggle", "done"};
  d.action_words = {{"turn left", "rotate left"},
                    {"turn right", "rotate right"},
                    {"move forward", "go forward", "step forward", "move", "ahead"},
                    {"pick up", "pick", "grab", "take"},
                    {"put down", "release"},
                    {"open", "unlock", "open door", "use"},
                    {"wait", "noop", "no op"}};
  d.legend =
      "two characters a cell, as MiniGrid prints a grid: what it is (W wall, D door, L locked "
      "door, __ open door, K key, A ball, B box, G goal, V lava, F floor), then its colour (R "
      "red, G green or grey, B blue, P purple, Y yellow); the agent is a pair of arrows, >> VV "
      "<< ^^ facing east, south, west, north";
  d.make = [](const EnvParams& p) -> std::unique_ptr<Env> {
    return std::make_unique<MiniGridEnv>(p);
  };
  return d;
}

MiniGridEnv::MiniGridEnv(const MiniGridState& state) : MiniGridEnv(ParamsOf(state.task)) {
  LoadState(state);
}

std::string MiniGridEnv::PlaceAgent(const SymbolicState& s) {
  MiniGridState st = ExportState();
  if (s.x < 0 || s.y < 0 || s.x >= st.width || s.y >= st.height) {
    return fmt::format("cell ({}, {}) is outside the {}x{} level", s.x, s.y, st.width, st.height);
  }
  // The carried object leaves the grid (the first one of its kind, x-then-y order).
  st.carrying = kEmptyCell;
  if (s.carrying_type != 0) {
    bool found = false;
    for (int x = 0; x < st.width && !found; ++x) {
      for (int y = 0; y < st.height && !found; ++y) {
        Cell& c = st.At(x, y);
        if (c.type == s.carrying_type && c.colour == s.carrying_colour) {
          st.carrying = c;
          st.carrying.tag = 0;
          c = kEmptyCell;
          found = true;
        }
      }
    }
    if (!found) {
      return fmt::format("the level has no {} {} to carry", ColourName(s.carrying_colour),
                         TypeName(s.carrying_type));
    }
  }
  if (s.num_doors != kLevelDoors) {
    int k = 0;
    for (int x = 0; x < st.width; ++x) {
      for (int y = 0; y < st.height; ++y) {
        Cell& c = st.At(x, y);
        if (c.type != kDoor) continue;
        if (k < s.num_doors && k < kMaxSymbolicDoors) c.state = s.door_states[k];
        ++k;
      }
    }
    if (k != s.num_doors) {
      return fmt::format("the state lists {} door(s), the level has {}", s.num_doors, k);
    }
  }
  const Cell& here = st.At(s.x, s.y);
  const bool standable = here.type == kEmpty || here.type == kFloor || here.type == kGoal ||
                         (here.type == kDoor && here.state == kOpen);
  if (!standable) {
    return fmt::format("cell ({}, {}) holds a {}, where the agent cannot stand", s.x, s.y,
                       TypeName(here.type));
  }
  st.agent_pos = {s.x, s.y};
  st.agent_dir = s.dir;
  st.step_count = 0;
  try {
    LoadState(st);
  } catch (const std::invalid_argument& err) {
    return err.what();
  }
  return "";
}

int MiniGridEnv::DoorAt(int x, int y) const {
  int k = 0;
  for (int cx = 0; cx < core_.width; ++cx) {
    for (int cy = 0; cy < core_.height; ++cy) {
      if (core_.At(cx, cy).type != kDoor) continue;
      if (cx == x && cy == y) return k;
      ++k;
    }
  }
  return -1;
}

}  // namespace mira::env
