#include "mira/rl/ppo.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "mira/core/blob.h"
#include "mira/core/check.h"
#include "mira/core/crash_point.h"
#include "mira/core/error.h"
#include "mira/core/sys.h"
#include "mira/nn/distributions.h"
#include "mira/rl/distill.h"
#include "mira/rl/gae.h"

namespace mira::rl {

namespace {

constexpr std::string_view kStateMagic = "miraPPO1";
// Below this many rows per part a thread hand-off costs more than the rows. Measured with `mira
// bench train configs/doorkey.yaml --set threads=2` (RGB, minibatch 64, 16 envs): 18.8k frames/s
// with 64 (nothing split), 28.5k with 32 or 16 (minibatches split), 29.4k with 8 (the 16-env
// rollout forward too).
constexpr int kMinRowsPerPart = 8;

// How many parts a batch is split into: a function of the batch size and the thread count only,
// so a forward and its backward always agree and results never depend on timing.
int PartsFor(int batch, int threads) {
  return std::max(1, std::min(threads, batch / kMinRowsPerPart));
}
// Version 2 added the spike limit's norms (a version-1 state restores with none recorded).
constexpr uint32_t kStateVersion = 2;

}  // namespace

PpoAgent::PpoAgent(const PpoOptions& options, const nn::ActorCriticSpec& spec, env::BatchEnv& envs,
                   uint64_t seed)
    : options_(options),
      envs_(envs),
      net_(spec, core::DeriveSeed(seed, "network")),
      adam_(0, options.adam),
      pool_(options.threads),
      policy_rng_(core::DeriveSeed(seed, "policy")),
      shuffle_rng_(core::DeriveSeed(seed, "minibatches")),
      kl_coef_(options.loss.kl_coef),
      spike_(options.grad_spike_clip, options.grad_spike_window) {
  MIRA_CHECK(net_.ObsBytes() == envs.ObsBytes(), "network input and env observation differ");
  MIRA_CHECK(net_.NumActions() == envs.NumActions(), "network and env disagree on actions");
  MIRA_CHECK(options.minibatch_size > 0 && options.epochs > 0, "bad PPO options");
  adam_ = nn::Adam(net_.NumParams(), options.adam);
  const int n = envs.NumEnvs();
  const int max_batch = std::max(options.minibatch_size, n);
  for (int p = 0; p < pool_.Threads(); ++p) {
    workspaces_.push_back(net_.MakeWorkspace(max_batch));
    grads_.emplace_back(net_.NumParams(), 0.0f);
  }
  steps_.resize(n);
  const int ob = envs.ObsBytes();
  const int a = envs.NumActions();
  fwd_obs_.resize(static_cast<size_t>(n) * ob);
  fwd_dirs_.resize(n);
  fwd_env_.resize(n);
  actions_.resize(n);
  fwd_logits_.resize(static_cast<size_t>(n) * a);
  fwd_values_.resize(n);
  row_log_probs_.resize(a);
  const size_t mb = options.minibatch_size;
  mb_obs_.resize(mb * ob);
  mb_dirs_.resize(mb);
  mb_actions_.resize(mb);
  mb_log_probs_.resize(mb * a);
  mb_old_values_.resize(mb);
  mb_advantages_.resize(mb);
  mb_returns_.resize(mb);
  mb_logits_.resize(mb * a);
  mb_values_.resize(mb);
  mb_dlogits_.resize(mb * a);
  mb_dvalues_.resize(mb);
  mb_teacher_.resize(mb * a);
  mb_has_teacher_.resize(mb);
  mb_bias_.resize(mb * a);
  envs_.ResetAll();
}

PpoAgent::~PpoAgent() = default;

void PpoAgent::ParallelForward(std::span<const uint8_t> obs, std::span<const int> dirs, int batch,
                               std::span<float> logits, std::span<float> values) {
  const int ob = net_.ObsBytes();
  const int a = net_.NumActions();
  const int parts = PartsFor(batch, pool_.Threads());
  const auto part = [&](int p) {
    const auto [lo, hi] = core::ThreadPool::Split(batch, parts, p);
    if (hi <= lo) return;
    const int rows = hi - lo;
    net_.Forward(obs.subspan(static_cast<size_t>(lo) * ob, static_cast<size_t>(rows) * ob),
                 dirs.subspan(lo, rows), rows, *workspaces_[p],
                 logits.subspan(static_cast<size_t>(lo) * a, static_cast<size_t>(rows) * a),
                 values.subspan(lo, rows));
  };
  pool_.RunParts(parts, part);
}

int64_t PpoAgent::Collect(std::vector<env::Episode>& finished, const IterationHooks& hooks) {
  ActionBias* bias = hooks.bias;
  const int n = envs_.NumEnvs();
  const int ob = envs_.ObsBytes();
  const int a = envs_.NumActions();
  const bool fragments = options_.batch_mode == BatchMode::kFragments;
  const int64_t per_env = options_.batch_size / n;
  MIRA_CHECK(!fragments || per_env * n == options_.batch_size,
             "fragment batches need batch_size divisible by num_envs");
  for (auto& s : steps_) {
    s.obs.clear(), s.directions.clear(), s.actions.clear(), s.episode_step.clear();
    s.log_probs.clear(), s.values.clear(), s.rewards.clear(), s.next_values.clear();
    s.discounts.clear();
    s.frames = 0;
    s.ends.clear(), s.bootstrap.clear(), s.bootstrap_obs.clear(), s.bootstrap_dirs.clear();
    s.teacher_probs.clear(), s.has_teacher.clear();
    s.logit_bias.clear();
  }
  if (hooks.recorder) hooks.recorder->Begin(n);
  const bool bias_in_loss = bias != nullptr && bias->InLoss();
  std::vector<char> active(n, 1);
  int64_t collected = 0;
  while (true) {
    // The envs still collecting, packed into one forward batch.
    int k = 0;
    const auto obs = envs_.Obs();
    const auto dirs = envs_.Directions();
    for (int i = 0; i < n; ++i) {
      if (!active[i]) continue;
      std::memcpy(fwd_obs_.data() + static_cast<size_t>(k) * ob,
                  obs.data() + static_cast<size_t>(i) * ob, ob);
      fwd_dirs_[k] = dirs[i];
      fwd_env_[k] = i;
      ++k;
    }
    if (k == 0) break;
    core::CrashPoint("rollout");
    const double forward_start = core::MonotonicSeconds();
    ParallelForward(std::span<const uint8_t>(fwd_obs_).first(static_cast<size_t>(k) * ob),
                    std::span<const int>(fwd_dirs_).first(k), k,
                    std::span<float>(fwd_logits_).first(static_cast<size_t>(k) * a),
                    std::span<float>(fwd_values_).first(k));
    std::fill(actions_.begin(), actions_.end(), -1);
    for (int j = 0; j < k; ++j) {
      const int i = fwd_env_[j];
      if (bias) {
        const std::span<float> row =
            std::span<float>(fwd_logits_).subspan(static_cast<size_t>(j) * a, a);
        if (bias_in_loss) {
          // Record what the bias added, so that the update adds the same (ActionBias::InLoss).
          EnvSteps& t = steps_[i];
          t.logit_bias.insert(t.logit_bias.end(), row.begin(), row.end());
          bias->Bias(i, row);
          float* added = t.logit_bias.data() + t.logit_bias.size() - a;
          for (int q = 0; q < a; ++q) added[q] = row[q] - added[q];
        } else {
          bias->Bias(i, row);
        }
      }
      if (hooks.teacher) {
        EnvSteps& t = steps_[i];
        t.teacher_probs.resize(t.teacher_probs.size() + a, 0.0f);
        const bool has = hooks.teacher->Target(
            i, std::span<float>(t.teacher_probs).subspan(t.teacher_probs.size() - a, a));
        if (!has) std::fill(t.teacher_probs.end() - a, t.teacher_probs.end(), 0.0f);
        t.has_teacher.push_back(has ? 1 : 0);
      }
      nn::LogSoftmax<float>(
          std::span<const float>(fwd_logits_).subspan(static_cast<size_t>(j) * a, a), a,
          row_log_probs_);
      const int action = nn::SampleCategorical<float>(row_log_probs_, policy_rng_);
      actions_[i] = action;
      EnvSteps& s = steps_[i];
      s.obs.insert(s.obs.end(), fwd_obs_.begin() + static_cast<size_t>(j) * ob,
                   fwd_obs_.begin() + static_cast<size_t>(j + 1) * ob);
      s.directions.push_back(fwd_dirs_[j]);
      s.actions.push_back(action);
      s.episode_step.push_back(envs_.EpisodeLengths()[i]);
      s.log_probs.insert(s.log_probs.end(), row_log_probs_.begin(), row_log_probs_.end());
      s.values.push_back(fwd_values_[j]);
      if (hooks.recorder) {
        hooks.recorder->Record(i, envs_.At(i), envs_.CurrentLevels()[i], envs_.EpisodeLengths()[i]);
      }
    }
    const double step_start = core::MonotonicSeconds();
    time_.rollout_forward += step_start - forward_start;
    envs_.Step(actions_);
    const auto rewards = envs_.Rewards();
    const auto ends = envs_.Ends();
    const auto frames = envs_.StepFrames();
    for (int j = 0; j < k; ++j) {
      const int i = fwd_env_[j];
      EnvSteps& s = steps_[i];
      const env::EpisodeEnd& e = ends[i];
      s.rewards.push_back(hooks.rewards ? hooks.rewards->Shape(i, static_cast<float>(rewards[i]), e)
                                        : static_cast<float>(rewards[i]));
      s.next_values.push_back(0.0f);
      const int took = frames.empty() ? 1 : frames[i];
      if (!frames.empty()) {
        s.discounts.push_back(static_cast<float>(std::pow(options_.gamma, took)));
      }
      collected += took;
      const int index = static_cast<int>(s.rewards.size()) - 1;
      if (e.finished) {
        s.ends.push_back(
            static_cast<uint8_t>(e.terminated ? StepEnd::kTerminated : StepEnd::kTruncated));
        finished.push_back(e.Record(i));
        if (!e.terminated) {
          const auto final_obs = envs_.FinalObs(i);
          s.bootstrap.push_back(index);
          s.bootstrap_obs.insert(s.bootstrap_obs.end(), final_obs.begin(), final_obs.end());
          s.bootstrap_dirs.push_back(envs_.FinalDirection(i));
        }
        if (!fragments && collected >= options_.batch_size) active[i] = 0;
      } else {
        s.ends.push_back(static_cast<uint8_t>(StepEnd::kNone));
      }
      s.frames += took;
      if (fragments && s.frames >= per_env) {
        active[i] = 0;
        if (!e.finished) {
          // The fragment stops mid-episode: bootstrap from where it stopped.
          const auto now = envs_.Obs().subspan(static_cast<size_t>(i) * ob, ob);
          s.bootstrap.push_back(index);
          s.bootstrap_obs.insert(s.bootstrap_obs.end(), now.begin(), now.end());
          s.bootstrap_dirs.push_back(envs_.Directions()[i]);
        }
      }
    }
    time_.env_steps += core::MonotonicSeconds() - step_start;
  }

  // Values of the observations that bootstrap, in forward batches of up to num_envs.
  std::vector<std::pair<int, int>> pending;  // (env, step)
  std::vector<uint8_t> boot_obs;
  std::vector<int> boot_dirs;
  for (int i = 0; i < n; ++i) {
    for (size_t b = 0; b < steps_[i].bootstrap.size(); ++b)
      pending.emplace_back(i, steps_[i].bootstrap[b]);
    boot_obs.insert(boot_obs.end(), steps_[i].bootstrap_obs.begin(), steps_[i].bootstrap_obs.end());
    boot_dirs.insert(boot_dirs.end(), steps_[i].bootstrap_dirs.begin(),
                     steps_[i].bootstrap_dirs.end());
  }
  for (size_t start = 0; start < pending.size(); start += n) {
    const int rows = static_cast<int>(std::min<size_t>(n, pending.size() - start));
    ParallelForward(
        std::span<const uint8_t>(boot_obs).subspan(start * ob, static_cast<size_t>(rows) * ob),
        std::span<const int>(boot_dirs).subspan(start, rows), rows,
        std::span<float>(fwd_logits_).first(static_cast<size_t>(rows) * a),
        std::span<float>(fwd_values_).first(rows));
    for (int r = 0; r < rows; ++r) {
      const auto [i, step] = pending[start + r];
      steps_[i].next_values[step] = fwd_values_[r];
    }
  }

  // GAE per env, then one flat batch in env order.
  Rollout& out = rollout_;
  int total = 0;
  for (const auto& s : steps_) total += static_cast<int>(s.rewards.size());
  out.size = total;
  out.obs_bytes = ob;
  out.num_actions = a;
  out.obs.resize(static_cast<size_t>(total) * ob);
  out.directions.resize(total);
  out.actions.resize(total);
  out.log_probs.resize(static_cast<size_t>(total) * a);
  out.values.resize(total);
  out.rewards.resize(total);
  out.advantages.resize(total);
  out.returns.resize(total);
  out.env_index.resize(total);
  out.episode_step.resize(total);
  out.ends.resize(total);
  const bool taught = hooks.teacher != nullptr;
  out.teacher_probs.resize(taught ? static_cast<size_t>(total) * a : 0);
  out.has_teacher.resize(taught ? total : 0);
  const bool biased = bias_in_loss;
  out.logit_bias.resize(biased ? static_cast<size_t>(total) * a : 0);
  const float gamma = static_cast<float>(options_.gamma);
  const float lambda = static_cast<float>(options_.gae_lambda);
  int at = 0;
  for (int i = 0; i < n; ++i) {
    const EnvSteps& s = steps_[i];
    const int m = static_cast<int>(s.rewards.size());
    if (m == 0) continue;
    std::span<const StepEnd> ends(reinterpret_cast<const StepEnd*>(s.ends.data()), s.ends.size());
    ComputeGae(s.rewards, s.values, s.next_values, ends, gamma, lambda,
               std::span<float>(out.advantages).subspan(at, m),
               std::span<float>(out.returns).subspan(at, m), s.discounts);
    std::copy(s.obs.begin(), s.obs.end(), out.obs.begin() + static_cast<size_t>(at) * ob);
    std::copy(s.directions.begin(), s.directions.end(), out.directions.begin() + at);
    std::copy(s.actions.begin(), s.actions.end(), out.actions.begin() + at);
    std::copy(s.log_probs.begin(), s.log_probs.end(),
              out.log_probs.begin() + static_cast<size_t>(at) * a);
    std::copy(s.values.begin(), s.values.end(), out.values.begin() + at);
    std::copy(s.rewards.begin(), s.rewards.end(), out.rewards.begin() + at);
    std::copy(s.episode_step.begin(), s.episode_step.end(), out.episode_step.begin() + at);
    std::copy(s.ends.begin(), s.ends.end(), out.ends.begin() + at);
    std::fill(out.env_index.begin() + at, out.env_index.begin() + at + m, i);
    if (taught) {
      std::copy(s.teacher_probs.begin(), s.teacher_probs.end(),
                out.teacher_probs.begin() + static_cast<size_t>(at) * a);
      std::copy(s.has_teacher.begin(), s.has_teacher.end(), out.has_teacher.begin() + at);
    }
    if (biased) {
      std::copy(s.logit_bias.begin(), s.logit_bias.end(),
                out.logit_bias.begin() + static_cast<size_t>(at) * a);
    }
    at += m;
  }
  if (hooks.recorder) hooks.recorder->Flatten();
  return collected;
}

void PpoAgent::Update(PpoIterationStats& stats, double distill_coef) {
  const Rollout& r = rollout_;
  const int m = r.size;
  const int ob = r.obs_bytes;
  const int a = r.num_actions;
  const int mb = std::min(options_.minibatch_size, m);
  order_.resize(m);
  for (int i = 0; i < m; ++i) order_[i] = i;

  PpoLossConfig loss_config = options_.loss;
  loss_config.kl_coef = kl_coef_;
  double sum_kl = 0, sum_clip = 0, sum_entropy = 0, sum_policy = 0, sum_value = 0, sum_loss = 0,
         sum_norm = 0, sum_distill = 0;
  int count = 0;
  bool stop = false;
  for (int epoch = 0; epoch < options_.epochs && !stop; ++epoch) {
    for (int i = m - 1; i > 0; --i) {
      std::swap(order_[i], order_[static_cast<int>(shuffle_rng_.UniformInt(0, i + 1))]);
    }
    for (int start = 0; start < m && !stop; start += mb) {
      core::CrashPoint("update");
      const int b = std::min(mb, m - start);
      // Each thread takes a part of the minibatch's rows from gather to backward (one job for
      // all of it); the parts' losses and gradients are means over the whole minibatch, so
      // they add up to its. Times are the calling thread's (part 0).
      const int parts = PartsFor(b, pool_.Threads());
      part_stats_.assign(static_cast<size_t>(parts), PpoLossStats{});
      part_distill_.assign(static_cast<size_t>(parts), 0.0);
      const auto part = [&](int p) {
        std::fill(grads_[p].begin(), grads_[p].end(), 0.0f);
        const auto [lo, hi] = core::ThreadPool::Split(b, parts, p);
        if (hi <= lo) return;
        const double gather_start = core::MonotonicSeconds();
        for (int j = lo; j < hi; ++j) {
          const int src = order_[start + j];
          std::memcpy(mb_obs_.data() + static_cast<size_t>(j) * ob,
                      r.obs.data() + static_cast<size_t>(src) * ob, ob);
          mb_dirs_[j] = r.directions[src];
          mb_actions_[j] = r.actions[src];
          std::memcpy(mb_log_probs_.data() + static_cast<size_t>(j) * a,
                      r.log_probs.data() + static_cast<size_t>(src) * a, sizeof(float) * a);
          mb_old_values_[j] = r.values[src];
          mb_advantages_[j] = r.advantages[src];
          mb_returns_[j] = r.returns[src];
          if (!r.logit_bias.empty()) {
            std::memcpy(mb_bias_.data() + static_cast<size_t>(j) * a,
                        r.logit_bias.data() + static_cast<size_t>(src) * a, sizeof(float) * a);
          }
          if (distill_coef > 0) {
            mb_has_teacher_[j] = r.has_teacher[src];
            std::memcpy(mb_teacher_.data() + static_cast<size_t>(j) * a,
                        r.teacher_probs.data() + static_cast<size_t>(src) * a, sizeof(float) * a);
          }
        }
        const int rows = hi - lo;
        const size_t at = static_cast<size_t>(lo) * a, ra = static_cast<size_t>(rows) * a;
        const double forward_start = core::MonotonicSeconds();
        const std::span<float> logits = std::span<float>(mb_logits_).subspan(at, ra);
        const std::span<float> values = std::span<float>(mb_values_).subspan(lo, rows);
        net_.Forward(std::span<const uint8_t>(mb_obs_).subspan(static_cast<size_t>(lo) * ob,
                                                               static_cast<size_t>(rows) * ob),
                     std::span<const int>(mb_dirs_).subspan(lo, rows), rows, *workspaces_[p],
                     logits, values);
        if (!r.logit_bias.empty()) {
          // The policy that acted had these logits plus the injected bias: the learner is scored
          // with the same bias, so the ratio and KL compare like with like and the bias is not
          // distilled into the network (its gradient is the biased softmax's).
          for (size_t q = 0; q < ra; ++q) logits[q] += mb_bias_[at + q];
        }
        const std::span<float> dlogits = std::span<float>(mb_dlogits_).subspan(at, ra);
        const std::span<float> dvalues = std::span<float>(mb_dvalues_).subspan(lo, rows);
        PpoBatchView<float> view{rows,
                                 a,
                                 logits,
                                 values,
                                 std::span<const int>(mb_actions_).subspan(lo, rows),
                                 std::span<const float>(mb_log_probs_).subspan(at, ra),
                                 std::span<const float>(mb_old_values_).subspan(lo, rows),
                                 std::span<const float>(mb_advantages_).subspan(lo, rows),
                                 std::span<const float>(mb_returns_).subspan(lo, rows),
                                 b};
        part_stats_[p] = PpoLoss<float>(view, loss_config, dlogits, dvalues);
        if (distill_coef > 0) {
          part_distill_[p] = DistillationLoss<float>(
              rows, a, logits, std::span<const float>(mb_teacher_).subspan(at, ra),
              std::span<const uint8_t>(mb_has_teacher_).subspan(lo, rows), distill_coef, dlogits,
              b);
        }
        const double backward_start = core::MonotonicSeconds();
        net_.Backward(*workspaces_[p], dlogits, dvalues, grads_[p]);
        if (p == 0) {
          time_.gather += forward_start - gather_start;
          time_.update_forward += backward_start - forward_start;
          time_.backward += core::MonotonicSeconds() - backward_start;
        }
      };
      const double run_start = core::MonotonicSeconds();
      const double own_before = time_.gather + time_.update_forward + time_.backward;
      pool_.RunParts(parts, part);
      if (parts > 1) {
        const double own = time_.gather + time_.update_forward + time_.backward - own_before;
        time_.wait += std::max(0.0, core::MonotonicSeconds() - run_start - own);
      }
      PpoLossStats s = part_stats_[0];
      double distill = part_distill_[0];
      for (int p = 1; p < parts; ++p) {
        const PpoLossStats& q = part_stats_[static_cast<size_t>(p)];
        s.loss += q.loss, s.policy_loss += q.policy_loss, s.value_loss += q.value_loss;
        s.entropy += q.entropy, s.kl += q.kl, s.clip_fraction += q.clip_fraction;
        distill += part_distill_[static_cast<size_t>(p)];
      }
      s.loss += distill;
      sum_distill += distill;
      const double sum_start = core::MonotonicSeconds();
      // The parts' gradients summed in part order, their norm and Adam's step, each thread on its
      // own range of the parameters (one thread: the whole range, in the same order).
      std::vector<float>& g = grads_[0];
      const size_t np = g.size();
      const int ranges = pool_.Threads();
      const auto range = [&](int p) {
        constexpr size_t kAlign = nn::Adam::kUpdateAlign;
        const auto [lo, hi] =
            core::ThreadPool::Split(static_cast<int>((np + kAlign - 1) / kAlign), ranges, p);
        return std::pair<size_t, size_t>{std::min(np, static_cast<size_t>(lo) * kAlign),
                                         std::min(np, static_cast<size_t>(hi) * kAlign)};
      };
      range_squares_.assign(static_cast<size_t>(ranges), 0.0);
      range_finite_.assign(static_cast<size_t>(ranges), 1);
      pool_.RunParts(ranges, [&](int p) {
        const auto [lo, hi] = range(p);
        for (int q = 1; q < parts; ++q) {
          const std::vector<float>& gq = grads_[q];
          for (size_t i = lo; i < hi; ++i) g[i] += gq[i];
        }
        const std::span<const float> mine(g.data() + lo, hi - lo);
        range_finite_[p] =
            std::all_of(mine.begin(), mine.end(), [](float v) { return std::isfinite(v); });
        range_squares_[p] = nn::GradSquares<float>(mine);
      });
      const double optimizer_start = core::MonotonicSeconds();
      time_.backward += optimizer_start - sum_start;
      if (!std::isfinite(s.loss)) {
        const bool bad_logits =
            std::any_of(mb_logits_.begin(), mb_logits_.begin() + static_cast<size_t>(b) * a,
                        [](float v) { return !std::isfinite(v); });
        throw core::RuntimeError(
            fmt::format("the PPO loss is not finite at update {} (the network's {} are{} finite)",
                        updates_ + 1, bad_logits ? "logits" : "values", bad_logits ? " not" : ""));
      }
      const bool finite =
          std::all_of(range_finite_.begin(), range_finite_.end(), [](uint8_t f) { return f != 0; });
      for (size_t q = 0; !finite && q < np; ++q) {
        if (std::isfinite(g[q])) continue;
        std::string tensor = "?";
        for (const auto& t : net_.ParamTensors()) {
          if (static_cast<int>(q) >= t.offset && static_cast<int>(q) < t.offset + t.Size())
            tensor = t.name;
        }
        throw core::RuntimeError(
            fmt::format("non-finite gradient for tensor '{}' at update {}", tensor, updates_ + 1));
      }
      double squares = 0.0;
      for (const double r2 : range_squares_) squares += r2;
      const double norm = std::sqrt(squares);
      double max_norm = options_.max_grad_norm;
      const double spike_limit = spike_.Limit();
      // With both limits, the lower one.
      if (spike_limit > 0.0 && (max_norm <= 0.0 || spike_limit < max_norm)) max_norm = spike_limit;
      spike_.Record(norm);
      const double factor = nn::ClipFactor(norm, max_norm);
      const bool clip = factor != 1.0;
      stats.clipped_updates += clip;
      const float scale = static_cast<float>(factor);
      const double lr = options_.lr.At(updates_);
      adam_.Advance();
      pool_.RunParts(ranges, [&](int p) {
        const auto [lo, hi] = range(p);
        if (clip) {
          for (size_t i = lo; i < hi; ++i) g[i] *= scale;
        }
        adam_.Update(net_.Params(), g, lr, lo, hi);
      });
      time_.optimizer += core::MonotonicSeconds() - optimizer_start;
      ++updates_;
      stats.learning_rate = lr;
      sum_kl += s.kl, sum_clip += s.clip_fraction, sum_entropy += s.entropy;
      sum_policy += s.policy_loss, sum_value += s.value_loss, sum_loss += s.loss, sum_norm += norm;
      ++count;
      if (options_.kl_stop > 0 && s.kl > options_.kl_stop) stop = true;
    }
  }
  const double c = std::max(count, 1);
  stats.approx_kl = sum_kl / c;
  stats.clip_fraction = sum_clip / c;
  stats.entropy_loss = -sum_entropy / c;
  stats.policy_gradient_loss = sum_policy / c;
  stats.value_loss = sum_value / c;
  stats.loss = sum_loss / c;
  stats.grad_norm = sum_norm / c;
  stats.distill_loss = sum_distill / c;
  stats.minibatch_updates = count;
  // RLlib's adaptive KL coefficient.
  if (options_.loss.kl_coef > 0) {
    if (stats.approx_kl > 2.0 * options_.kl_target) {
      kl_coef_ *= 1.5;
    } else if (stats.approx_kl < 0.5 * options_.kl_target) {
      kl_coef_ *= 0.5;
    }
  }
  stats.kl_coef = kl_coef_;
}

PpoIterationStats PpoAgent::Iterate(std::vector<env::Episode>& finished, AdvantageShaper* shaper,
                                    ActionBias* bias) {
  IterationHooks hooks;
  hooks.advantages = shaper;
  hooks.bias = bias;
  return Iterate(finished, hooks);
}

PpoIterationStats PpoAgent::Iterate(std::vector<env::Episode>& finished,
                                    const IterationHooks& hooks) {
  AdvantageShaper* shaper = hooks.advantages;
  PpoIterationStats stats;
  time_ = {};
  const double t0 = core::MonotonicSeconds();
  const int64_t frames = Collect(finished, hooks);
  Rollout& r = rollout_;
  stats.steps = r.size;
  stats.frames = frames;
  // Explained variance of the value predictions for the returns.
  double mean_ret = 0, mean_err = 0;
  for (int i = 0; i < r.size; ++i) mean_ret += r.returns[i], mean_err += r.returns[i] - r.values[i];
  mean_ret /= std::max(r.size, 1);
  mean_err /= std::max(r.size, 1);
  double var_ret = 0, var_err = 0;
  for (int i = 0; i < r.size; ++i) {
    const double d = r.returns[i] - mean_ret;
    const double e = r.returns[i] - r.values[i] - mean_err;
    var_ret += d * d, var_err += e * e;
  }
  stats.explained_variance = var_ret > 0 ? 1.0 - var_err / var_ret : std::nan("");
  if (shaper && shaper->BeforeNormalisation()) shaper->Shape(r);
  if (options_.normalize_advantages && r.size > 1) {
    double mean = 0, var = 0;
    for (int i = 0; i < r.size; ++i) mean += r.advantages[i];
    mean /= r.size;
    for (int i = 0; i < r.size; ++i) var += (r.advantages[i] - mean) * (r.advantages[i] - mean);
    const double inv_std = 1.0 / (std::sqrt(var / r.size) + 1e-8);
    for (int i = 0; i < r.size; ++i)
      r.advantages[i] = static_cast<float>((r.advantages[i] - mean) * inv_std);
  }
  if (shaper && !shaper->BeforeNormalisation()) shaper->Shape(r);
  const double t1 = core::MonotonicSeconds();
  if (hooks.teacher && r.size > 0) {
    int64_t taught = 0;
    for (uint8_t h : r.has_teacher) taught += h;
    stats.teacher_fraction = static_cast<double>(taught) / r.size;
  }
  Update(stats, hooks.teacher ? hooks.distill_coef : 0.0);
  stats.rollout_seconds = t1 - t0;
  stats.update_seconds = core::MonotonicSeconds() - t1;
  time_.advantages = stats.rollout_seconds - time_.rollout_forward - time_.env_steps;
  stats.time = time_;
  return stats;
}

std::string PpoAgent::SaveState() const {
  core::BlobWriter w(kStateMagic, kStateVersion);
  w.String(net_.Save());
  w.String(adam_.Save());
  for (const core::Rng* rng : {&policy_rng_, &shuffle_rng_}) {
    for (uint64_t word : rng->GetState()) w.U64(word);
  }
  w.F64(kl_coef_);
  w.U64(static_cast<uint64_t>(updates_));
  w.String(envs_.SaveState());
  const std::vector<double> norms = spike_.Norms();
  w.U64(norms.size());
  for (const double v : norms) w.F64(v);
  return w.Finish();
}

void PpoAgent::LoadState(std::string_view blob) {
  core::BlobReader in(blob, kStateMagic, kStateVersion, "PPO agent state");
  const std::string net_blob = in.String();
  const std::string adam_blob = in.String();
  core::Rng::State rng_states[2];
  for (auto& st : rng_states) {
    for (uint64_t& word : st) word = in.U64();
  }
  const double kl_coef = in.F64();
  const int64_t updates = static_cast<int64_t>(in.U64());
  const std::string envs = in.String();
  std::vector<double> norms;
  if (in.version() >= 2) {
    const uint64_t n = in.U64();
    for (uint64_t k = 0; k < n; ++k) norms.push_back(in.F64());
  }
  in.ExpectEnd();
  // The norms are checked (count against the window, values) before anything is applied.
  nn::SpikeLimit spike(options_.grad_spike_clip, options_.grad_spike_window);
  try {
    spike.Restore(norms);
  } catch (const core::RuntimeError& e) {
    in.Fail(e.what());
  }
  // Everything parsed: apply (the envs, network and Adam check their own sizes first).
  try {
    envs_.LoadState(envs);
  } catch (const core::RuntimeError& e) {
    in.Fail(e.what());
  }
  net_.Load(net_blob);
  adam_.Load(adam_blob);
  policy_rng_.SetState(rng_states[0]);
  shuffle_rng_.SetState(rng_states[1]);
  kl_coef_ = kl_coef;
  updates_ = updates;
  spike_ = std::move(spike);
}

}  // namespace mira::rl
