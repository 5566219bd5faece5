// The MiniGrid / BabyAI engine: one grid core with MiniGrid 3.1's exact step function and 7x7
// partial observation, used by DoorKey, LavaCrossing, RedBlueDoors, GoToRedBall and our
// Distracted DoorKey (MiniGrid 3.1.0's semantics; recorded episodes in tests/data/golden/).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mira/env/env.h"

namespace mira::env {

// MiniGrid's object type codes (OBJECT_TO_IDX).
enum ObjectType : uint8_t {
  kUnseen = 0,
  kEmpty = 1,
  kWall = 2,
  kFloor = 3,
  kDoor = 4,
  kKey = 5,
  kBall = 6,
  kBox = 7,
  kGoal = 8,
  kLava = 9,
  kAgent = 10,
};

// MiniGrid's colour codes (COLOR_TO_IDX).
enum Colour : uint8_t { kRed = 0, kGreen = 1, kBlue = 2, kPurple = 3, kYellow = 4, kGrey = 5 };
inline constexpr int kNumColours = 6;

// MiniGrid's door state codes (STATE_TO_IDX); every other object encodes 0.
enum DoorState : uint8_t { kOpen = 0, kClosed = 1, kLocked = 2 };

// MiniGrid's actions.
enum MiniGridAction : int {
  kLeft = 0,
  kRight = 1,
  kForward = 2,
  kPickup = 3,
  kDrop = 4,
  kToggle = 5,
  kDone = 6,
};
inline constexpr int kNumMiniGridActions = 7;

// One cell: MiniGrid's encoding (type, colour, state) plus a tag of ours. Its first three bytes
// are exactly the observation bytes, so observation writing copies cells.
struct Cell {
  uint8_t type = kEmpty;
  uint8_t colour = 0;
  uint8_t state = 0;
  uint8_t tag = 0;  // 1 + index of the GoTo target this object is; 0 = not a target

  bool operator==(const Cell&) const = default;
  // Same MiniGrid encoding (the tag is ours and invisible to MiniGrid).
  bool SameEncoding(const Cell& o) const {
    return type == o.type && colour == o.colour && state == o.state;
  }
};

inline constexpr Cell kEmptyCell{kEmpty, 0, 0, 0};
inline constexpr Cell kGreyWall{kWall, kGrey, 0, 0};

// A grid position (x = column from the left, y = row from the top).
struct Pos {
  int x = 0;
  int y = 0;
  bool operator==(const Pos&) const = default;
};

// Which MiniGrid/BabyAI task a grid plays: decides the post-step rules and the subgoal phases.
enum class Task : uint8_t {
  kDoorKey,            // MiniGrid-DoorKey-NxN
  kLavaCrossing,       // MiniGrid-LavaCrossingS*N*
  kRedBlueDoors,       // MiniGrid-RedBlueDoors-*: red door then blue door rule
  kGoToRedBall,        // BabyAI-GoToRedBall*: success when facing a target
  kDistractedDoorKey,  // ours: DoorKey plus balls and boxes
};

inline constexpr int kMaxGridSide = 16;  // DoorKey-16x16 and RedBlueDoors-8x8 (16 x 8)
// Padding of grey walls around the largest grid, as wide as the view reaches (6 cells), so the
// view never needs a bounds check: out-of-grid cells read as the grey walls MiniGrid shows.
inline constexpr int kGridPad = kViewSize - 1;
inline constexpr int kGridStride = kMaxGridSide + 2 * kGridPad;  // 28
inline constexpr int kGridCells = kGridStride * kGridStride;
inline constexpr int kMaxTargets = 16;  // BabyAI GoTo targets (every red ball at reset)
inline constexpr int kNoPos = -1;       // a flat index meaning "nowhere" (e.g. carried)

// The complete dynamic state of a MiniGrid episode, in the engine's own flat layout: cells in a
// padded kGridStride x kGridStride array, positions as flat indices. A plain struct so the
// generators, the subgoal code and the text renderings can read and build it directly.
struct GridCore {
  static constexpr std::array<Cell, kGridCells> AllWalls() {
    std::array<Cell, kGridCells> walls{};
    walls.fill(kGreyWall);
    return walls;
  }

  std::array<Cell, kGridCells> cells = AllWalls();  // cells[Index(x, y)]; off-grid: grey walls
  int width = 0;
  int height = 0;
  int agent = 0;               // flat index of the agent's cell
  int dir = 0;                 // 0 east, 1 south, 2 west, 3 north
  Cell carrying = kEmptyCell;  // type kEmpty = carrying nothing
  int step_count = 0;
  int max_steps = 0;
  Task task = Task::kDoorKey;
  bool done = false;
  // RedBlueDoors: where the red and blue doors are (kNoPos elsewhere).
  int red_door = kNoPos;
  int blue_door = kNoPos;
  // BabyAI GoTo: the verifier's target positions (re-read after every drop) and where each
  // tracked target object is now (kNoPos while carried).
  int num_targets = 0;
  std::array<int, kMaxTargets> target_pos{};
  std::array<int, kMaxTargets> tracked_pos{};

  // Flat index of (x, y); valid for -kGridPad <= x, y < kMaxGridSide + kGridPad.
  static constexpr int Index(int x, int y) { return (y + kGridPad) * kGridStride + x + kGridPad; }
  static constexpr int X(int index) { return index % kGridStride - kGridPad; }
  static constexpr int Y(int index) { return index / kGridStride - kGridPad; }
  Cell& At(int x, int y) { return cells[Index(x, y)]; }
  const Cell& At(int x, int y) const { return cells[Index(x, y)]; }
  bool InGrid(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  Pos AgentPos() const { return {X(agent), Y(agent)}; }

  // Makes a width x height grid of empty cells (grey walls all around it, outside) and clears
  // the agent and extras.
  void Clear(int grid_width, int grid_height);
  // MiniGrid's wall_rect: the outline of a w x h rectangle at (x, y) in grey walls.
  void WallRect(int x, int y, int w, int h);
};

// Flat-index step of the forward vector of each direction.
inline constexpr std::array<int, 4> kDirStep = {1, kGridStride, -1, -kGridStride};
// Forward vectors (dx, dy) of each direction.
inline constexpr std::array<Pos, 4> kDirVec = {{{1, 0}, {0, 1}, {-1, 0}, {0, -1}}};

// A MiniGrid state in plain coordinates, for loading exact states (golden traces, the memory
// graph) and exporting them. The inverse pair LoadState / ExportState round-trips.
struct MiniGridState {
  Task task = Task::kDoorKey;
  int width = 0;
  int height = 0;
  std::vector<Cell> cells;  // row-major: cells[y * width + x]; tags are optional (see LoadState)
  Pos agent_pos;
  int agent_dir = 0;
  Cell carrying = kEmptyCell;  // kEmpty = nothing
  std::string mission;
  int max_steps = 0;
  int step_count = 0;
  Pos red_door_pos{-1, -1};  // RedBlueDoors
  Pos blue_door_pos{-1, -1};
  std::vector<Pos> goto_targets;  // GoTo: the verifier's target positions ({-1,-1} = none)

  Cell& At(int x, int y) { return cells[static_cast<size_t>(y) * width + x]; }
  const Cell& At(int x, int y) const { return cells[static_cast<size_t>(y) * width + x]; }
};

// A MiniGrid-family environment (registry names doorkey, lavacrossing, redbluedoors, redball,
// distracted_doorkey). Step and WriteObs allocate nothing.
class MiniGridEnv final : public Env {
 public:
  // Makes the env for `params` (resolved here), on level seed 0 until the first Reset.
  explicit MiniGridEnv(const EnvParams& params);
  // Makes the env of `state`'s task and loads `state` (LoadState).
  explicit MiniGridEnv(const MiniGridState& state);

  // The Env interface (env.h).
  const EnvParams& Params() const override { return params_; }
  int NumActions() const override { return kNumMiniGridActions; }
  void Reset(uint64_t level_seed) override;
  StepResult Step(int action) override;
  bool Done() const override { return core_.done; }
  void WriteObs(ObsMode mode, uint8_t* out) const override;
  int Direction() const override { return core_.dir; }
  int StepCount() const override { return core_.step_count; }
  int MaxSteps() const override { return core_.max_steps; }
  const std::string& Mission() const override { return mission_; }
  std::string Ascii() const override;
  std::unique_ptr<Env> Clone() const override;
  SymbolicState Symbolic() const override;
  std::string PlaceAgent(const SymbolicState& s) override;
  int DoorAt(int x, int y) const override;

  // Replaces the whole state with `state` (any task, grid up to 16 x 16). Cells may carry target
  // tags; if none does, the objects at `goto_targets` become the tracked targets. Throws
  // std::invalid_argument when the state is inconsistent.
  void LoadState(const MiniGridState& state);
  // The current state, tags included.
  MiniGridState ExportState() const;
  // The 7x7x3 symbolic observation (image[vx][vy][c]) into `out` (kSymbolicObsSize bytes).
  void WriteSymbolicObs(uint8_t* out) const;

  // Read access to the engine state (subgoal phases, text renderings, tests).
  const GridCore& Core() const { return core_; }
  Task GetTask() const { return core_.task; }
  int Width() const { return core_.width; }
  int Height() const { return core_.height; }
  Pos AgentPos() const { return core_.AgentPos(); }
  const Cell& CellAt(int x, int y) const { return core_.At(x, y); }
  const Cell& Carrying() const { return core_.carrying; }

 private:
  double SuccessReward() const {
    return 1.0 -
           0.9 * (static_cast<double>(core_.step_count) / static_cast<double>(core_.max_steps));
  }

  EnvParams params_;
  Task task_;  // the task params_ make; a loaded state may play another until the next Reset
  GridCore core_;
  std::string mission_;
};

// MiniGrid's Grid.__str__ picture of a grid core (2 characters per cell, rows newline-terminated).
std::string MiniGridAscii(const GridCore& core);

// One row of the view's visibility pass (spec 5.2): given the row's incoming visibility `vis`
// and its transparent cells `transparent` (bit vx), returns the row's final visibility in bits
// 0..6 and the marks it makes on the row above in bits 8..14. Exposed for an exhaustive test.
uint32_t VisibilityRow(uint32_t vis, uint32_t transparent);

// "red", "green", ... for a colour code.
const char* ColourName(int colour);
// "wall", "door", ... for a type code.
const char* TypeName(int type);

}  // namespace mira::env
