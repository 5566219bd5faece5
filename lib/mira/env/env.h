// The environment interface every simulator implements, and the registry that makes them by name.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace mira::env {

inline constexpr int kViewSize = 7;  // MiniGrid agent_view_size
inline constexpr int kSymbolicObsSize =
    kViewSize * kViewSize * 3;                               // image[vx][vy][c], column first
inline constexpr int kTilePixels = 8;                        // RGB tile size
inline constexpr int kRgbSide = kViewSize * kTilePixels;     // 56
inline constexpr int kRgbObsSize = kRgbSide * kRgbSide * 3;  // rgb[row][col][c]

// Success as MiniGrid counts it (and every table of ours): the episode terminated, not
// truncated, with a positive reward. `reward` may be the last step's or the episode's return:
// these envs reward only the step that ends the episode.
inline bool IsSuccess(bool terminated, double reward) { return terminated && reward > 0.0; }

// What an observation holds: MiniGrid's 7x7x3 encoding, its 56x56x3 agent-view picture, or
// FrozenLake's state index (one byte).
enum class ObsMode { kSymbolic, kRgb, kIndex };

// Bytes an observation of `mode` takes.
int ObsSize(ObsMode mode);
// "symbolic", "rgb", "index".
const char* ObsModeName(ObsMode mode);

// What one step returns (MiniGrid / Gymnasium semantics).
struct StepResult {
  double reward = 0.0;
  bool terminated = false;
  bool truncated = false;
};

// Parameters of an environment as a config gives them. A value of 0 (or -1 where 0 is a real
// value) means "this env's default"; ResolveParams fills it in.
struct EnvParams {
  std::string name;          // registry name: doorkey, lavacrossing, ...
  int size = 0;              // grid size (doorkey 5/6/8/16, lavacrossing 9/11, redbluedoors 6/8,
                             // frozenlake map 4/8)
  int rivers = 0;            // lavacrossing: number of lava rivers
  int num_distractors = -1;  // redball: distractor objects (0 = NoDists); distracted_doorkey:
                             // balls and boxes added
  bool grey = false;         // redball: grey distractors (GoToRedBallGrey)
  bool slippery = true;      // frozenlake
  int max_steps = 0;         // step limit (and MiniGrid's reward scale); 0 = the env's own default

  bool operator==(const EnvParams&) const = default;
};

// A parameter that is invalid for the env it is given to; `param` is the EnvParams field name.
class ParamError : public std::invalid_argument {
 public:
  ParamError(std::string param, const std::string& message)
      : std::invalid_argument(message), param_(std::move(param)) {}
  const std::string& param() const { return param_; }

 private:
  std::string param_;
};

class Env;

// One field of EnvParams a config can set (config key env.<name>). The schema's env.* keys are
// made from this list (env.cpp), each env declares which of them it reads (EnvDescription).
// Adding a parameter: a field in EnvParams, an entry in ParamFields, and the declaration of each
// env that reads it.
struct ParamField {
  std::string name;                        // EnvParams field name
  int EnvParams::*int_member = nullptr;    // an integer field, or
  bool EnvParams::*bool_member = nullptr;  // a boolean field
  int int_unset = 0;                       // the value meaning "this env's default"
  bool bool_unset = false;                 // the value an env that does not read it must keep
  double min = 0.0, max = 0.0;             // integer fields: the schema's range
  std::string description;                 // the schema's help text
};
// Every field of EnvParams besides name, in a stable order.
const std::vector<ParamField>& ParamFields();

// One parameter an env reads, for `mira envs list` and the config schema.
struct ParamDoc {
  std::string name;          // EnvParams field name (config key env.<name>)
  std::string default_text;  // e.g. "8"
  std::string allowed;       // e.g. "5, 6, 8 or 16"
  std::string description;
  // The name this parameter had in this env's configs before (e.g. redball's num_dists): such
  // configs still read, and runs made before the rename keep their config hash.
  std::string former_name = {};
};

// What an env is and how it behaves, declared in the env's own file (doorkey.cpp, ...): nothing
// above env/ names an env, it asks its description.
struct EnvDescription {
  std::string name;       // registry name
  std::string reference;  // the MiniGrid / Gymnasium id it reproduces, or "mira" for our own
  std::string summary;    // one line
  int num_actions = 0;
  std::vector<ObsMode> obs_modes;  // supported observation modes, default first
  std::vector<ParamDoc> params;    // parameters besides name
  // The names of its actions by index, and the other words an answer may use for each (lower
  // case; ParseAction).
  std::vector<std::string> action_names;
  std::vector<std::vector<std::string>> action_words;
  // The agent faces a direction (MiniGrid); FrozenLake's agent has none.
  bool has_direction = true;
  // A MiniGrid world: objects to carry, doors, and the skills of skills/ (MiniGridEnv).
  bool grid_world = true;
  // How to read Ascii().
  std::string legend;
  // Checks the parameters this env reads and fills their defaults (ResolveParams has refused
  // the ones it does not read); throws ParamError.
  void (*resolve)(EnvParams& params) = nullptr;
  // Makes the env from resolved params.
  std::unique_ptr<Env> (*make)(const EnvParams& params) = nullptr;
  // Turns stochastic dynamics off (FrozenLake's slips), for replaying stored sequences of
  // intended moves; nullptr where the dynamics are deterministic already.
  void (*make_deterministic)(EnvParams& params) = nullptr;

  // Whether `params` lists `param` (an EnvParams field name).
  bool Reads(const std::string& param) const;
};

inline constexpr int kMaxSymbolicDoors = 4;  // doors a SymbolicState records
// SymbolicState::num_doors meaning "the level's own doors, as they are" (graph files may leave
// the doors out; PlaceAgent then keeps the level's).
inline constexpr uint8_t kLevelDoors = 0xFF;

// The symbolic state the memory graph stores (never pixels, so it works for every observation
// mode): the agent's cell, direction, carried object and door states.
struct SymbolicState {
  int x = 0;                    // agent column (FrozenLake: map column)
  int y = 0;                    // agent row (FrozenLake: map row)
  int dir = 0;                  // 0 east, 1 south, 2 west, 3 north; 0 where there is none
  uint8_t carrying_type = 0;    // MiniGrid type code of the carried object; 0 = nothing
  uint8_t carrying_colour = 0;  // MiniGrid colour code (0 when nothing is carried)
  uint8_t num_doors = 0;        // doors in the grid (at most kMaxSymbolicDoors are recorded)
  std::array<uint8_t, kMaxSymbolicDoors> door_states{};  // MiniGrid state codes, x-then-y order

  bool operator==(const SymbolicState&) const = default;
};

// A simulator. Stepping allocates nothing; observations go into caller-owned buffers.
class Env {
 public:
  virtual ~Env() = default;

  // The resolved parameters this env was made with.
  virtual const EnvParams& Params() const = 0;
  virtual int NumActions() const = 0;

  // Generates the level for `level_seed` (deterministic: same seed, same level) and starts it.
  virtual void Reset(uint64_t level_seed) = 0;
  // Applies one action. Calling Step after termination or truncation is a bug (MIRA_CHECK).
  virtual StepResult Step(int action) = 0;
  // True once the episode has terminated or been truncated.
  virtual bool Done() const = 0;

  // Writes the current observation (ObsSize(mode) bytes) into `out`.
  virtual void WriteObs(ObsMode mode, uint8_t* out) const = 0;
  // The agent's direction (0 east, 1 south, 2 west, 3 north); 0 where there is none.
  virtual int Direction() const = 0;
  virtual int StepCount() const = 0;
  virtual int MaxSteps() const = 0;
  virtual const std::string& Mission() const = 0;

  // A picture for people (rows top first, newline-terminated).
  virtual std::string Ascii() const = 0;
  // An independent copy of the full state.
  virtual std::unique_ptr<Env> Clone() const = 0;
  // Separates the random streams of stochastic dynamics (FrozenLake's slips) between envs
  // that play the same level seeds, e.g. DeriveSeed(run_seed, "env.dynamics", env_index) in a
  // VecEnv. Deterministic envs ignore it; the default stream is 0.
  virtual void SetDynamicsStream(uint64_t /*stream*/) {}
  // The episode counter that, with the level seed and the dynamics stream, seeds stochastic
  // dynamics: the value the next Reset uses. Checkpoints save and restore it; deterministic
  // envs have none (always 0).
  virtual uint64_t EpisodeIndex() const { return 0; }
  virtual void SetEpisodeIndex(uint64_t /*index*/) {}
  // The symbolic state now; envs without one report only their direction.
  virtual SymbolicState Symbolic() const {
    SymbolicState s;
    s.dir = Direction();
    return s;
  }
  // Puts the agent (of an env reset on the state's level) into symbolic state `s`: its cell and
  // direction, the carried object (taken off the grid), door states (unless kLevelDoors); the
  // step count restarts. Returns an error message ("" on success): a cell outside the level or
  // one the agent cannot stand on, an object the level does not have.
  virtual std::string PlaceAgent(const SymbolicState& /*s*/) {
    return "this env has no symbolic states";
  }
  // The index (x-then-y order, as SymbolicState::door_states) of the door at cell (x, y), or -1.
  virtual int DoorAt(int /*x*/, int /*y*/) const { return -1; }
};

// Every env the registry can make, in a stable order.
const std::vector<EnvDescription>& ListEnvs();
// The description of `name`, or nullptr.
const EnvDescription* FindEnv(const std::string& name);
// The description of a registered env (MIRA_CHECK: `name` is one).
const EnvDescription& DescribeEnv(const std::string& name);
// The names of an env's actions, by action index: MiniGrid's "left", "right", "forward",
// "pickup", "drop", "toggle", "done"; FrozenLake's "left", "down", "right", "up".
const std::vector<std::string>& ActionNames(const std::string& env_name);
// Checks `params` against its env and fills the env's defaults; throws ParamError.
EnvParams ResolveParams(const EnvParams& params);
// Makes an env from resolved params (ResolveParams is applied again, so raw params work too).
std::unique_ptr<Env> MakeEnv(const EnvParams& params);
// `params` with stochastic dynamics turned off (FrozenLake's slips): the env stored and
// suggested segments are replayed in, since they are sequences of intended moves (the paper's
// FrozenLake prompt asks for trajectories "under deterministic dynamics").
EnvParams DeterministicParams(const EnvParams& params);

}  // namespace mira::env
