// MIRA, the paper's Algorithm "Shaped PPO actor": PPO whose advantages are replaced by
//   Ã_t = η_t·A_t + ξ_t·Ū·U_t     (Ū = max(mean |A|, floor), Assumption 1b)
// after GAE and advantage normalisation, with U_t from the memory graph (shaping/utility.h) and
// the graph evolving by the Evolving-Memory-Graph algorithm (memory/graph.h): agent segments
// offered after every batch, inactive segments pruned.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <deque>
#include <map>
#include <utility>

#include "mira/core/blob.h"
#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/run_files.h"
#include "mira/env/subgoal.h"
#include "mira/llm/injection.h"
#include "mira/llm/offline.h"
#include "mira/llm/online.h"
#include "mira/memory/graph.h"
#include "mira/memory/graph_file.h"
#include "mira/memory/oracle.h"
#include "mira/memory/segments.h"
#include "mira/methods/llm_columns.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"
#include "mira/shaping/advantage.h"
#include "mira/shaping/schedule.h"
#include "mira/shaping/shaper.h"
#include "mira/shaping/utility.h"

namespace mira::methods {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kMiraStateMagic = "miraMIR1";
// 2: the switched teacher's counters; 3: per-stage trigger streaks, situation injections;
// 4: the stage each env's episode has reached (stage clocks).
constexpr uint32_t kMiraStateVersion = 4;

struct MiraSettings {
  memory::MaintenanceOptions maintenance;
  memory::Graph::TargetClock target_clock = memory::Graph::TargetClock::kStage;
  shaping::UtilityOptions utility;
  memory::Frame frame = memory::Frame::kTarget;
  shaping::Schedule xi, eta;
  double delta = 0.9;
  double adv_floor = 0.05;
  bool before_normalisation = false;
  experiment::AgentSegments agent_segments = experiment::AgentSegments::kSuccessful;
  double agent_min_r_hat = 0.5;
  double validate_fraction = 0.5;
  int64_t snapshot_every = 10;
  int64_t total_frames = 1;
  size_t success_window = 100;
  llm::OnlineOptions online;  // online guidance (llm/online.h)
  llm::InjectionOptions injection;
};

MiraSettings SettingsFrom(const experiment::Experiment& x) {
  const experiment::MemorySection& m = x.memory;
  const experiment::ShapingSection& sh = x.shaping;
  const experiment::LlmSection& l = x.llm;
  MiraSettings s;
  s.maintenance.prune_window = m.prune_window;
  s.maintenance.max_nodes = m.max_nodes;
  s.maintenance.delta_c = m.delta_c;
  s.target_clock = m.prune_clock;
  s.utility.similarity.high = sh.sim_high;
  s.utility.similarity.mid = sh.sim_mid;
  s.utility.similarity.low = sh.sim_low;
  s.utility.similarity.use_direction = env::DescribeEnv(x.env.name).has_direction;
  s.utility.alignment = sh.alignment;
  s.utility.colour_tokens = sh.goal_tokens == experiment::GoalTokens::kEntityColourPhase;
  s.frame = m.frame;
  s.xi = sh.xi;
  s.eta = sh.eta;
  s.delta = sh.delta;
  s.adv_floor = sh.adv_floor;
  s.before_normalisation = sh.order == experiment::ShapingOrder::kBeforeNormalisation;
  s.agent_segments = m.agent_segments;
  s.agent_min_r_hat = m.agent_min_r_hat;
  s.validate_fraction = m.validate_fraction;
  s.snapshot_every = m.snapshot_every;
  s.total_frames = x.train.total_frames;
  s.success_window = static_cast<size_t>(x.train.stats_window);
  s.online.budget = l.online_budget;
  s.online.switch_at = l.switch_at;
  s.online.trigger.per_stage = l.trigger_per_stage;
  s.online.trigger.streak = l.online_trigger;
  s.online.trigger.cooldown = l.online_cooldown;
  s.online.min_xi = l.online_min_xi;
  s.online.views = l.online_views;
  s.online.penalty = l.injection_penalty;
  s.online.penalty_cap = l.injection_cap;
  s.online.xi0 = std::max(0.0, s.xi.Value(0.0, NAN));
  s.online.frame = s.frame;
  s.online.has_direction = env::DescribeEnv(x.env.name).has_direction;
  s.injection.scope = l.injection_scope;
  s.injection.in_loss =
      s.injection.scope == llm::InjectionOptions::Scope::kSituation && l.injection_in_loss;
  s.injection.max_steps = l.injection_steps;
  s.injection.half_life = l.injection_half_life;
  return s;
}

class MiraMethod final : public Method {
 public:
  explicit MiraMethod(const experiment::Experiment& x)
      : settings_(SettingsFrom(x)),
        env_name_(x.env.name),
        online_(x.env, settings_.online.budget > 0 ? OnlineTemplate(x) : llm::PromptTemplate{},
                settings_.online),
        envs_(MakeVecEnv(x)),
        agent_(PpoOptionsFrom(x), ModelSpec(x), envs_, x.seed),
        shaper_(graph_, recorder_,
                {settings_.utility, settings_.adv_floor, settings_.before_normalisation}),
        stages_(envs_.NumEnvs()),
        injection_(envs_, settings_.injection) {
    env_params_ = x.env;
    if (x.llm.offline_queries > 0 || settings_.online.budget > 0) {
      client_ = MakeLlmClient(x);
    }
    if (settings_.online.budget > 0 && settings_.online.switch_at < 1.0) {
      // The paper's Q5: later online questions go to another teacher, screened or not.
      late_client_ = MakeLlmClient(LateTeacher(x));
    }
    if (!x.memory.init.empty()) {
      const fs::path& path = x.memory.init;
      memory::GraphFile file = memory::LoadGraphFile(path);
      if (file.env != x.env.name) {
        throw core::ConfigError(path.string() + ": a graph for env '" + file.env +
                                "', the experiment trains on '" + x.env.name + "' (memory.init)");
      }
      memory::PrepareGraph(file.graph, x.env, path.string());
      graph_ = std::move(file.graph);
      size_t foreign = 0;
      for (const memory::Segment& s : graph_.Segments()) {
        if (s.level && std::find(x.train_levels.begin(), x.train_levels.end(), *s.level) ==
                           x.train_levels.end()) {
          ++foreign;
        }
      }
      spdlog::info("memory graph from {}: {} goal(s) and subgoal(s), {} segment(s)", path.string(),
                   graph_.Goals().size(), graph_.Segments().size());
      if (foreign > 0 && settings_.frame == memory::Frame::kLevel) {
        spdlog::warn(
            "{}: {} segment(s) belong to levels outside env.train_levels and will not "
            "shape anything",
            path.string(), foreign);
      }
    }
    if (const int stage = x.memory.oracle_from_stage; stage >= 0) {
      memory::OracleOptions o;
      o.from_stage = stage;
      graph_ = memory::OraclePrior(x.env, x.train_levels, o);
      spdlog::info("memory graph: oracle prior from plan stage {}: {} segment(s) on {} level(s)",
                   stage, graph_.Segments().size(), x.train_levels.size());
    }
    if (x.llm.offline_queries > 0) {
      // The offline prior is asked for in Begin, where the run folder (for the call log) is known.
      offline_prompt_ = OfflineTemplate(x);
      offline_levels_ = OfflineLevels(x);
    }
    EnsureFinalGoal(x);
    AnchorPrior("memory graph");
  }

  void Begin(const core::RunFolder& run, bool resumed) override {
    if (client_) client_->SetCallLog(run.LlmCalls());
    if (late_client_) late_client_->SetCallLog(run.LlmCalls());
    if (!client_ || resumed || offline_levels_.empty()) return;
    llm::OfflineReport report;
    graph_ =
        llm::BuildOfflinePrior(env_params_, offline_levels_, offline_prompt_, *client_, &report);
    spdlog::info(
        "offline prior ({} provider): {} queries, {} accepted, {} segment(s) ({} dropped, {} "
        "step(s) cut), {} cache hit(s)",
        client_->GetProvider().Name(), report.queries, report.accepted, report.segments,
        report.segments_dropped, report.steps_cut, client_->Counters().cache_hits);
    memory::SaveGraphFile(run.PriorGraph(), graph_, env_name_);
    for (const memory::GoalNode& g : graph_.Goals()) {
      if (g.final_goal) final_goal_ = g.id;
    }
    AnchorPrior("offline prior");
  }

 private:
  // memory.frame target: the prior's segments, recorded on their levels, are re-expressed
  // relative to their phase's target so that they guide every level (memory/segments.h).
  void AnchorPrior(const char* what) {
    graph_.SetTargetClock(settings_.target_clock);
    if (settings_.frame != memory::Frame::kTarget) return;
    const int n = memory::AnchorToTargets(graph_, env_params_);
    if (n > 0) {
      spdlog::info("{}: {} segment(s) anchored at their phase's target (memory.frame target)", what,
                   n);
    }
  }

  void EnsureFinalGoal(const experiment::Experiment& x) {
    // The final goal the agent's successful last phases serve.
    for (const memory::GoalNode& g : graph_.Goals()) {
      if (g.final_goal) {
        final_goal_ = g.id;
        break;
      }
    }
    if (final_goal_.empty()) {
      const auto probe = env::MakeEnv(x.env);
      probe->Reset(x.train_levels.front());
      memory::GoalNode g;
      g.text = env::SubgoalText(env::FinalSubgoal(*probe));
      g.tokens = memory::SubgoalTokenSet(env::FinalSubgoal(*probe));
      g.final_goal = true;
      int n = 0;
      while (graph_.FindGoal(fmt::format("g{}", n))) ++n;
      g.id = fmt::format("g{}", n);
      final_goal_ = g.id;
      graph_.AddGoal(std::move(g));
    }
  }

 public:
  std::vector<std::string> ExtraColumns() const override {
    return {"shaping/xi",
            "shaping/eta",
            "shaping/xi_over_eta",
            "shaping/u_mean",
            "shaping/u_nonzero_frac",
            "shaping/adv_abs_mean",
            "memory/nodes",
            "memory/segments",
            "memory/added",
            "memory/replaced",
            "memory/validated",
            "memory/pruned",
            "llm/queries_offline",
            "llm/queries_online",
            "llm/completions",
            "llm/cache_hits",
            "llm/screened_out",
            "llm/errors",
            "llm/grafts",
            "llm/injections_active",
            "llm/tokens_in",
            "llm/tokens_out"};
  }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    const double progress = static_cast<double>(frames_) / settings_.total_frames;
    const shaping::ShapingWeights w =
        shaping::WeightsAt(settings_.xi, settings_.eta, settings_.delta, progress, SuccessRate());
    shaper_.SetWeights(w);
    const memory::GraphCounters before = graph_.Counters();
    episodes_.clear();
    rl::IterationHooks hooks;
    hooks.advantages = &shaper_;
    hooks.bias = &injection_;
    hooks.recorder = &recorder_;
    const rl::PpoIterationStats s = agent_.Iterate(episodes_, hooks);
    finished.insert(finished.end(), episodes_.begin(), episodes_.end());
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());

    // The memory graph after the batch: contributions, agent segments, clocks, pruning.
    for (uint64_t id : shaper_.Result().contributors) graph_.Touch(id);
    if (settings_.agent_segments != experiment::AgentSegments::kOff) OfferAgentSegments();
    for (const shaping::EpisodeStages::Ended& e :
         stages_.Add(shaping::TraceOf(agent_.LastRollout(), recorder_), shaper_.Runs())) {
      graph_.CountEpisode(e.level, e.stage);
    }
    for (const auto& e : episodes_) {
      successes_.push_back(env::IsSuccess(e.terminated, e.episode_return));
      if (successes_.size() > settings_.success_window) successes_.pop_front();
    }
    graph_.Prune(settings_.maintenance);
    if (settings_.online.budget > 0) {
      online_.AfterBatch(shaping::TraceOf(agent_.LastRollout(), recorder_), shaper_.Runs(),
                         shaper_.Result().u, w.xi, progress, *client_, late_client_.get(), graph_,
                         injection_);
    }
    injection_.Advance(s.frames);
    frames_ += s.steps;

    const memory::GraphCounters& after = graph_.Counters();
    stats.extra = {w.xi,
                   w.eta,
                   w.delta_t,
                   shaper_.Stats().u_mean,
                   shaper_.Stats().u_nonzero_frac,
                   shaper_.Stats().adv_abs_mean,
                   static_cast<double>(graph_.Goals().size() + graph_.Segments().size()),
                   static_cast<double>(graph_.Segments().size()),
                   static_cast<double>(after.added - before.added),
                   static_cast<double>(after.replaced - before.replaced),
                   static_cast<double>(after.validated - before.validated),
                   static_cast<double>(after.pruned - before.pruned)};
    const llm::ClientCounters q = AllCounters();
    for (int64_t v : {q.queries_offline, q.queries_online, q.completions, q.cache_hits,
                      q.screened_out, q.errors, online_.Grafts()}) {
      stats.extra.push_back(static_cast<double>(v));
    }
    stats.extra.push_back(static_cast<double>(injection_.TakeBiasedSteps()));
    stats.extra.push_back(static_cast<double>(q.tokens_in));
    stats.extra.push_back(static_cast<double>(q.tokens_out));
    return s.steps;
  }

  void AfterIteration(const IterationStats& stats, const core::RunFolder& run,
                      bool final) override {
    const bool due =
        settings_.snapshot_every > 0 && stats.iterations % settings_.snapshot_every == 0;
    if (!due && !final) return;
    memory::SaveGraphFile(run.GraphSnapshot(stats.iterations), graph_, env_name_,
                          {stats.iterations, stats.total_timesteps});
  }

  std::string SaveState() const override {
    core::BlobWriter w(kMiraStateMagic, kMiraStateVersion);
    w.String(agent_.SaveState());
    w.String(memory::GraphToJson(graph_, env_name_));
    const memory::GraphCounters& c = graph_.Counters();
    for (int64_t v : {c.added, c.replaced, c.validated, c.pruned}) w.U64(static_cast<uint64_t>(v));
    w.U64(static_cast<uint64_t>(frames_));
    w.U64(successes_.size());
    for (bool b : successes_) w.U8(b ? 1 : 0);
    // The first teacher's counters here, the switched one's at the end (version 2).
    SaveCounters(client_ ? client_->Counters() : llm_counters_, w);
    w.String(final_goal_);
    w.U64(static_cast<uint64_t>(online_.Trigger().zero_streak));
    w.U64(static_cast<uint64_t>(online_.Trigger().since_query));
    w.U64(static_cast<uint64_t>(online_.Grafts()));
    injection_.Save(w);
    SaveCounters(late_client_ ? late_client_->Counters() : llm::ClientCounters{}, w);
    w.U32(static_cast<uint32_t>(online_.Trigger().stage_streaks.size()));
    for (const auto& [stage, streak] : online_.Trigger().stage_streaks) {
      w.I32(stage);
      w.U64(static_cast<uint64_t>(streak));
    }
    w.U32(static_cast<uint32_t>(stages_.Reached().size()));
    for (int stage : stages_.Reached()) w.I32(stage);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kMiraStateMagic, kMiraStateVersion, "MIRA state");
    if (in.version() < kMiraStateVersion) {
      in.Fail(
          fmt::format("a checkpoint of MIRA state version {}; this mira reads version {} (the "
                      "injection and trigger state changed): start the run again",
                      in.version(), kMiraStateVersion));
    }
    const std::string agent = in.String();
    memory::GraphFile file = memory::ParseGraph(in.String(), "checkpoint memory graph");
    memory::GraphCounters c;
    c.added = static_cast<int64_t>(in.U64());
    c.replaced = static_cast<int64_t>(in.U64());
    c.validated = static_cast<int64_t>(in.U64());
    c.pruned = static_cast<int64_t>(in.U64());
    const int64_t frames = static_cast<int64_t>(in.U64());
    const uint64_t count = in.U64();
    if (count > 10'000'000) in.Fail("implausible success window");
    std::deque<bool> successes;
    for (uint64_t i = 0; i < count; ++i) successes.push_back(in.U8() != 0);
    const llm::ClientCounters q = LoadCounters(in);
    const std::string final_goal = in.String();
    const int64_t zero_streak = static_cast<int64_t>(in.U64());
    const int64_t since_query = static_cast<int64_t>(in.U64());
    const int64_t grafts = static_cast<int64_t>(in.U64());
    injection_.Load(in);
    const llm::ClientCounters late = in.version() >= 2 ? LoadCounters(in) : llm::ClientCounters{};
    const uint32_t stages = in.U32();
    if (stages > 1024) in.Fail("implausible number of trigger streaks");
    std::map<int, int64_t> streaks;
    for (uint32_t k = 0; k < stages; ++k) {
      const int stage = in.I32();
      streaks[stage] = static_cast<int64_t>(in.U64());
    }
    const uint32_t envs = in.U32();
    if (envs != static_cast<uint32_t>(envs_.NumEnvs())) {
      in.Fail(
          fmt::format("the stages reached of {} env(s); this run has {}", envs, envs_.NumEnvs()));
    }
    std::vector<int> reached(envs);
    for (int& stage : reached) stage = in.I32();
    in.ExpectEnd();
    stages_.Restore(std::move(reached));
    online_.Trigger().stage_streaks = std::move(streaks);
    if (late_client_) late_client_->Counters() = late;
    online_.Trigger().zero_streak = zero_streak;
    online_.Trigger().since_query = since_query;
    online_.SetGrafts(grafts);
    if (client_) {
      client_->Counters() = q;
    } else {
      llm_counters_ = q;
    }
    final_goal_ = final_goal;
    agent_.LoadState(agent);
    graph_ = std::move(file.graph);
    graph_.SetTargetClock(settings_.target_clock);
    graph_.Counters() = c;
    frames_ = frames;
    successes_ = std::move(successes);
  }

  const nn::ActorCritic* Policy() const override { return &agent_.Network(); }

 private:
  double SuccessRate() const {
    if (successes_.empty()) return NAN;
    double n = 0;
    for (bool b : successes_) n += b ? 1.0 : 0.0;
    return n / static_cast<double>(successes_.size());
  }

  // Completed subgoal phases of the batch's finished episodes (of successful ones by default)
  // are offered to the graph as agent segments, r̂ from the env's shortest paths.
  void OfferAgentSegments() {
    const rl::Rollout& r = agent_.LastRollout();
    const auto& runs = shaper_.Runs();
    const auto& follows = shaper_.Result().follows;
    memory::AgentSegmentOptions options;
    options.min_r_hat = settings_.agent_min_r_hat;
    options.validate_fraction = settings_.validate_fraction;
    options.frame = settings_.frame;
    options.maintenance = settings_.maintenance;
    for (size_t k = 0; k < runs.size(); ++k) {
      const shaping::PhaseRun& run = runs[k];
      if (!run.completed || !run.episode_ended) continue;
      if (settings_.agent_segments == experiment::AgentSegments::kSuccessful &&
          !run.episode_success)
        continue;
      MIRA_CHECK(recorder_.Distances()[run.begin] != shaping::kDistanceNotComputed,
                 "a phase run starts where the rollout did not search a distance");
      memory::AgentPhase phase;
      phase.level = run.level;
      phase.subgoal = run.subgoal;
      phase.final_goal = run.last_in_episode && run.episode_success;
      phase.distance = recorder_.Distances()[run.begin];
      for (int t = run.begin; t < run.end; ++t) {
        phase.steps.push_back({recorder_.States()[t], r.actions[t]});
      }
      for (const shaping::Follow& f : follows[k])
        phase.followed.emplace_back(f.segment, f.fraction);
      memory::OfferAgentPhase(graph_, std::move(phase), final_goal_, options);
    }
  }

  MiraSettings settings_;
  std::string env_name_;
  env::EnvParams env_params_;
  std::unique_ptr<llm::Client> client_;  // for an offline prior or online guidance
  llm::PromptTemplate offline_prompt_;
  std::vector<uint64_t> offline_levels_;
  llm::ClientCounters llm_counters_;          // zeros when no LLM is asked
  std::unique_ptr<llm::Client> late_client_;  // llm.switch_at: the teacher asked later

  // Both teachers' counters, summed (the llm/* columns).
  llm::ClientCounters AllCounters() const {
    llm::ClientCounters q = client_ ? client_->Counters() : llm_counters_;
    if (late_client_) AddCounters(q, late_client_->Counters());
    return q;
  }
  llm::OnlineGuide online_;  // the online trigger, grafts and injections (llm/online.h)
  env::VecEnv envs_;
  rl::PpoAgent agent_;
  memory::Graph graph_;
  shaping::PhaseRecorder recorder_;  // before shaper_, which reads it
  shaping::UtilityShaper shaper_;
  shaping::EpisodeStages stages_;  // the stage each env's episode has reached
  llm::Injection injection_;       // after envs_, which it steps with
  std::string final_goal_;
  std::vector<env::Episode> episodes_;
  std::deque<bool> successes_;
  int64_t frames_ = 0;
};

}  // namespace

std::unique_ptr<Method> MakeMira(const experiment::Experiment& x) {
  return std::make_unique<MiraMethod>(x);
}

}  // namespace mira::methods
