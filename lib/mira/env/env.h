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

// One parameter of an env, for `mira envs list` and the config schema.
struct ParamDoc {
  std::string name;          // EnvParams field name (config key env.<name>)
  std::string default_text;  // e.g. "8"
  std::string allowed;       // e.g. "5, 6, 8 or 16"
  std::string description;
};

// What the registry knows about an env.
struct EnvDescription {
  std::string name;       // registry name
  std::string reference;  // the MiniGrid / Gymnasium id it reproduces, or "mira" for our own
  std::string summary;    // one line
  int num_actions = 0;
  std::vector<ObsMode> obs_modes;  // supported observation modes, default first
  std::vector<ParamDoc> params;    // parameters besides name
};

inline constexpr int kMaxSymbolicDoors = 4;  // doors a SymbolicState records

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
};

// Every env the registry can make, in a stable order.
const std::vector<EnvDescription>& ListEnvs();
// The description of `name`, or nullptr.
const EnvDescription* FindEnv(const std::string& name);
// The names of an env's actions, by action index: MiniGrid's "left", "right", "forward",
// "pickup", "drop", "toggle", "done"; FrozenLake's "left", "down", "right", "up".
const std::vector<std::string>& ActionNames(const std::string& env_name);
// Checks `params` against its env and fills the env's defaults; throws ParamError.
EnvParams ResolveParams(const EnvParams& params);
// Makes an env from resolved params (ResolveParams is applied again, so raw params work too).
std::unique_ptr<Env> MakeEnv(const EnvParams& params);

}  // namespace mira::env
