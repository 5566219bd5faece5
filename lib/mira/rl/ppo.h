// PPO (Schulman et al. 2017) over a VecEnv: rollouts in complete episodes or fixed fragments,
// GAE, advantage normalisation, epochs of shuffled minibatches, Adam, an optional adaptive KL
// penalty (as RLlib) and an optional KL early stop.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mira/core/rng.h"
#include "mira/core/thread_pool.h"
#include "mira/env/vec_env.h"
#include "mira/nn/actor_critic.h"
#include "mira/nn/optim.h"
#include "mira/rl/ppo_loss.h"

namespace mira::rl {

// How a batch is collected.
enum class BatchMode {
  kCompleteEpisodes,  // every env runs whole episodes until the batch holds batch_size steps
  kFragments,         // every env runs batch_size / num_envs env steps (options: at least)
};

struct PpoOptions {
  BatchMode batch_mode = BatchMode::kCompleteEpisodes;
  int64_t batch_size = 1024;  // steps per iteration (at least, in complete-episode mode)
  double gamma = 0.99;
  double gae_lambda = 0.95;
  bool normalize_advantages = true;  // over the whole batch
  int epochs = 4;
  int minibatch_size = 64;
  PpoLossConfig loss;
  double kl_target = 0.01;     // adaptive KL: the coefficient moves towards this KL (kl_coef > 0)
  double kl_stop = 0.0;        // stop the epochs when a minibatch's KL exceeds this; 0 = off
  double max_grad_norm = 0.0;  // 0 = no clipping
  // Spike clipping (nn::SpikeLimit): a minibatch's gradient norm is cut to grad_spike_clip times
  // the median of the last grad_spike_window norms; 0 = off. With max_grad_norm, the lower wins.
  double grad_spike_clip = 0.0;
  int grad_spike_window = 100;
  nn::LrSchedule lr = nn::LrSchedule::Constant(2.5e-4);
  nn::AdamOptions adam;
  int threads = 1;
};

// What one iteration did (SB3's train/* values plus timings).
struct PpoIterationStats {
  int64_t steps = 0;     // decisions collected (the batch's samples)
  int64_t frames = 0;    // environment steps they took (= steps unless actions are options)
  double approx_kl = 0;  // mean KL(behaviour || updated) over the minibatches
  double clip_fraction = 0;
  double entropy_loss = 0;  // -mean entropy (Stable-Baselines3's sign)
  double explained_variance = 0;
  double policy_gradient_loss = 0;
  double value_loss = 0;
  double loss = 0;
  double learning_rate = 0;     // of the last update
  double grad_norm = 0;         // mean global norm before clipping
  int clipped_updates = 0;      // minibatch updates whose gradient was scaled down
  double kl_coef = 0;           // the KL penalty coefficient after adaptation
  double distill_loss = 0;      // mean teacher cross-entropy term (times its coefficient)
  double teacher_fraction = 0;  // share of the batch's steps with a teacher target
  int minibatch_updates = 0;
  double rollout_seconds = 0;
  double update_seconds = 0;
  // Where the iteration's time went (wall seconds; mira bench train prints the split).
  struct TimeSplit {
    double rollout_forward = 0;  // the network acting, the envs' observations packed for it
    double env_steps = 0;        // stepping the envs and recording the steps
    double advantages = 0;       // bootstrap values, GAE, the flat batch, shaping (MIRA's utility),
                                 // normalisation
    double gather = 0;           // minibatches copied out of the rollout
    double update_forward = 0;   // the learner's forward and the PPO loss
    double backward = 0;         // gradients, summed over the threads
    double optimizer = 0;        // finiteness checks, clipping and Adam
    // The calling thread, done with its part of a minibatch (the times above), waiting for the
    // other threads to finish theirs.
    double wait = 0;
    TimeSplit& operator+=(const TimeSplit& o) {
      rollout_forward += o.rollout_forward, env_steps += o.env_steps, advantages += o.advantages;
      gather += o.gather, update_forward += o.update_forward, backward += o.backward;
      optimizer += o.optimizer, wait += o.wait;
      return *this;
    }
    double Total() const {
      return rollout_forward + env_steps + advantages + gather + update_forward + backward +
             optimizer + wait;
    }
  } time;
};

// The collected batch, flat and sample-major, as the update (and a shaper) sees it.
struct Rollout {
  int size = 0;
  int obs_bytes = 0;
  int num_actions = 0;
  std::vector<uint8_t> obs;
  std::vector<int> directions;
  std::vector<int> actions;
  std::vector<float> log_probs;  // size * num_actions: the behaviour policy
  std::vector<float> values;
  std::vector<float> rewards;
  std::vector<float> advantages;  // after GAE (and normalisation, then shaping)
  std::vector<float> returns;
  std::vector<int> env_index;     // which env each step came from
  std::vector<int> episode_step;  // the step's index within its episode (0-based)
  std::vector<uint8_t> ends;      // StepEnd of each step
  // With an ActionTeacher (else empty): per step, its target distribution (size * num_actions)
  // and whether it gave one.
  std::vector<float> teacher_probs;
  std::vector<uint8_t> has_teacher;
  // With an ActionBias whose InLoss() is true (else empty): what it added to each step's logits
  // (size * num_actions), added again to the learner's logits in the update.
  std::vector<float> logit_bias;
};

// Changes the advantages of a collected batch (MIRA's Ã = ηA + ξU): after GAE and, by default,
// after advantage normalisation.
class AdvantageShaper {
 public:
  virtual ~AdvantageShaper() = default;
  virtual void Shape(Rollout& rollout) = 0;
  // True to shape before normalisation (the shaped advantages are then normalised).
  virtual bool BeforeNormalisation() const { return false; }
};

// Adds a bias to the behaviour policy's logits while collecting (MIRA's soft logit injection).
// The stored behaviour log-probabilities include it. With InLoss() false the learner never sees
// the bias, so PPO's ratios pull the network towards the biased policy (the bias is distilled);
// with InLoss() true the update adds each step's recorded bias to the learner's logits too, so
// the policy being optimised is "network + bias" in acting and in the loss alike, and the
// network is not taught the bias.
class ActionBias {
 public:
  virtual ~ActionBias() = default;
  // Called once per step of env `env` before its action is sampled; may add to `logits`.
  virtual void Bias(int env, std::span<float> logits) = 0;
  virtual bool InLoss() const { return false; }
};

// Changes each step's reward before GAE (LLM-RS's potential-based shaping). The episodes' returns
// that env::Episode reports stay the environment's own.
class RewardShaper {
 public:
  virtual ~RewardShaper() = default;
  // Called after each step of env `env` (the envs of one VecEnv step in index order) with the
  // env's reward and how the step ended; returns the reward PPO learns from. When the episode
  // ended, the env has already been reset onto its next level.
  virtual float Shape(int env, float reward, const env::EpisodeEnd& end) = 0;
};

// A target action distribution per state (LLM4Teach's teacher), distilled into the policy:
// the loss gains coef * mean over the minibatch of the cross-entropy H(target, policy).
class ActionTeacher {
 public:
  virtual ~ActionTeacher() = default;
  // Called once per step of env `env` before its action is sampled: writes a distribution over
  // the actions into `probs` and returns true, or returns false when it has none for this state.
  virtual bool Target(int env, std::span<float> probs) = 0;
};

// Records what a method needs of each step beside the Rollout's own fields (MIRA: the symbolic
// state, the plan's subgoal, the phase distance, the level; shaping::PhaseRecorder), per env
// while collecting; Flatten lays the batch out in the Rollout's order (env 0's steps, then env
// 1's, ...: Rollout::env_index), before any AdvantageShaper runs.
class StepRecorder {
 public:
  virtual ~StepRecorder() = default;
  // A batch of `num_envs` envs begins: the last batch's steps are dropped.
  virtual void Begin(int num_envs) = 0;
  // Env `env` (`e`, on level `level`, `episode_step` steps into its episode) is about to act.
  virtual void Record(int env, const env::Env& e, uint64_t level, int episode_step) = 0;
  // Collection is over: the steps in the flat batch's order.
  virtual void Flatten() = 0;
};

// What a method adds to one PPO iteration (all optional).
struct IterationHooks {
  AdvantageShaper* advantages = nullptr;
  ActionBias* bias = nullptr;
  RewardShaper* rewards = nullptr;
  ActionTeacher* teacher = nullptr;
  StepRecorder* recorder = nullptr;
  double distill_coef = 0.0;  // weight of the teacher's cross-entropy (0: not distilled)
};

class PpoAgent {
 public:
  // The agent owns its network (built from `spec`, seeded from `seed`) and steps `envs`.
  PpoAgent(const PpoOptions& options, const nn::ActorCriticSpec& spec, env::BatchEnv& envs,
           uint64_t seed);
  ~PpoAgent();

  // Collects one batch, appending the episodes that ended, and updates the network.
  PpoIterationStats Iterate(std::vector<env::Episode>& finished, AdvantageShaper* shaper = nullptr,
                            ActionBias* bias = nullptr);
  // The same with every hook a method may add.
  PpoIterationStats Iterate(std::vector<env::Episode>& finished, const IterationHooks& hooks);

  const nn::ActorCritic& Network() const { return net_; }
  nn::ActorCritic& Network() { return net_; }
  const Rollout& LastRollout() const { return rollout_; }

  // Everything to continue exactly: parameters, Adam, RNG streams, VecEnv, KL coefficient,
  // update count and the spike limit's recent norms (a versioned binary blob).
  std::string SaveState() const;
  // Restores SaveState(); throws core::RuntimeError naming what does not match.
  void LoadState(std::string_view blob);

 private:
  // Collects one batch into rollout_; returns the env steps it took.
  int64_t Collect(std::vector<env::Episode>& finished, const IterationHooks& hooks);
  void Update(PpoIterationStats& stats, double distill_coef);
  // Forward of `batch` rows split over the pool (rows [begin, end) per part).
  void ParallelForward(std::span<const uint8_t> obs, std::span<const int> dirs, int batch,
                       std::span<float> logits, std::span<float> values);

  PpoOptions options_;
  env::BatchEnv& envs_;
  nn::ActorCritic net_;
  nn::Adam adam_;
  core::ThreadPool pool_;
  core::Rng policy_rng_;
  core::Rng shuffle_rng_;
  double kl_coef_;
  int64_t updates_ = 0;
  nn::SpikeLimit spike_;
  PpoIterationStats::TimeSplit time_;  // this iteration's, filled as it goes

  std::vector<std::unique_ptr<nn::ActorCritic::Workspace>> workspaces_;
  std::vector<std::vector<float>> grads_;
  Rollout rollout_;

  // Per-env step records during collection.
  struct EnvSteps {
    std::vector<uint8_t> obs;
    std::vector<int> directions, actions, episode_step;
    std::vector<float> log_probs, values, rewards, next_values, discounts;
    std::vector<uint8_t> ends;   // StepEnd
    std::vector<int> bootstrap;  // steps whose next value must be computed (truncations, cut end)
    std::vector<uint8_t> bootstrap_obs;
    std::vector<int> bootstrap_dirs;
    std::vector<float> teacher_probs;
    std::vector<uint8_t> has_teacher;
    std::vector<float> logit_bias;
    int64_t frames = 0;  // env steps collected (fragments end at batch_size / num_envs)
  };
  std::vector<EnvSteps> steps_;
  // Scratch, sized once.
  std::vector<uint8_t> fwd_obs_;
  std::vector<int> fwd_dirs_, fwd_env_, actions_;
  std::vector<float> fwd_logits_, fwd_values_, row_log_probs_;
  std::vector<int> order_;
  std::vector<uint8_t> mb_obs_;
  std::vector<int> mb_dirs_, mb_actions_;
  std::vector<float> mb_log_probs_, mb_old_values_, mb_advantages_, mb_returns_, mb_logits_,
      mb_values_, mb_dlogits_, mb_dvalues_, mb_teacher_;
  std::vector<uint8_t> mb_has_teacher_;
  std::vector<float> mb_bias_;
  std::vector<PpoLossStats> part_stats_;  // per thread part of a minibatch
  std::vector<double> part_distill_;
  std::vector<double> range_squares_;  // per thread range of the parameters
  std::vector<uint8_t> range_finite_;
};

}  // namespace mira::rl
