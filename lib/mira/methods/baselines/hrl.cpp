#include "mira/methods/baselines/hrl.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "mira/core/blob.h"
#include "mira/core/check.h"
#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/json_depth.h"
#include "mira/core/run_files.h"
#include "mira/llm/answer.h"
#include "mira/llm/offline.h"
#include "mira/methods/baselines/level_planner.h"
#include "mira/methods/llm_columns.h"
#include "mira/methods/llm_setup.h"
#include "mira/methods/ppo_method.h"
#include "mira/methods/registry.h"

namespace mira::methods {

namespace fs = std::filesystem;
using nlohmann::json;

void OptionRunner::Start(int action, const skills::WorldModel& world) {
  action_ = action;
  taken_ = 0;
  failed_ = false;
  if (action < static_cast<int>(options_->size())) {
    runner_.Start((*options_)[static_cast<size_t>(action)], world, step_cap_);
  }
}

int OptionRunner::Next(const env::MiniGridEnv& env, const skills::WorldModel& world) {
  const int num_options = static_cast<int>(options_->size());
  if (action_ >= num_options) {  // a primitive: one step
    return taken_++ == 0 ? action_ - num_options : -1;
  }
  if (taken_ >= step_cap_) {
    failed_ = true;  // cut at hrl.option_steps: the skill did not finish
    return -1;
  }
  const skills::SkillStep step = runner_.Step(env, world);
  if (step.status == skills::SkillStatus::kRunning) {
    ++taken_;
    return step.action;
  }
  if (step.status == skills::SkillStatus::kFailed) failed_ = true;
  if (taken_ == 0) {
    ++taken_;
    return env::kDone;  // nothing to do: the decision still costs a step
  }
  return -1;
}

OptionEnv::OptionEnv(env::VecEnv& inner, std::vector<skills::Skill> options, bool primitives,
                     int step_cap, double gamma)
    : inner_(inner),
      options_(std::move(options)),
      num_actions_(static_cast<int>(options_.size()) + (primitives ? inner.NumActions() : 0)),
      step_cap_(step_cap),
      gamma_(gamma),
      worlds_(inner.NumEnvs()),
      rewards_(inner.NumEnvs()),
      ends_(inner.NumEnvs()),
      decisions_(inner.NumEnvs()),
      frames_(inner.NumEnvs()),
      primitive_(inner.NumEnvs()),
      discount_(inner.NumEnvs()),
      running_(inner.NumEnvs()) {
  for (int i = 0; i < inner.NumEnvs(); ++i) runners_.emplace_back(&options_, step_cap_);
}

void OptionEnv::ResetAll() {
  inner_.ResetAll();
  for (int i = 0; i < NumEnvs(); ++i) {
    worlds_[i].Reset();
    worlds_[i].Observe(static_cast<const env::MiniGridEnv&>(inner_.At(i)), false);
    decisions_[i] = 0;
  }
}

void OptionEnv::Step(std::span<const int> actions) {
  const int n = NumEnvs();
  std::vector<double>& discount = discount_;
  std::vector<char>& running = running_;
  std::fill(discount.begin(), discount.end(), 1.0);
  std::fill(running.begin(), running.end(), 0);
  for (int i = 0; i < n; ++i) {
    rewards_[i] = 0.0;
    ends_[i] = env::EpisodeEnd{};
    frames_[i] = 0;
    if (actions[i] < 0) continue;
    MIRA_CHECK(actions[i] < num_actions_, "option index out of range");
    runners_[i].Start(actions[i], worlds_[i]);
    running[i] = 1;
    ++decisions_[i];
    ++counts_.decisions;
  }
  while (true) {
    bool any = false;
    for (int i = 0; i < n; ++i) {
      primitive_[i] = -1;
      if (!running[i]) continue;
      const auto& e = static_cast<const env::MiniGridEnv&>(inner_.At(i));
      primitive_[i] = runners_[i].Next(e, worlds_[i]);
      if (primitive_[i] < 0) {
        running[i] = 0;
        if (runners_[i].Failed()) ++counts_.failed;
      } else {
        any = true;
      }
    }
    if (!any) break;
    inner_.Step(primitive_);
    const auto rewards = inner_.Rewards();
    const auto ends = inner_.Ends();
    for (int i = 0; i < n; ++i) {
      if (primitive_[i] < 0) continue;
      rewards_[i] += discount[i] * rewards[i];
      discount[i] *= gamma_;
      ++frames_[i];
      ++counts_.frames;
      const auto& e = static_cast<const env::MiniGridEnv&>(inner_.At(i));
      if (ends[i].finished) {
        ends_[i] = ends[i];
        running[i] = 0;
        if (runners_[i].Failed()) ++counts_.failed;
        decisions_[i] = 0;
        worlds_[i].Reset();  // the env is on its next level already
      }
      worlds_[i].Observe(e, false);
    }
  }
}

std::string OptionEnv::SaveState() const {
  core::BlobWriter w("miraOPT1", 1);
  w.String(inner_.SaveState());
  w.U32(static_cast<uint32_t>(NumEnvs()));
  for (int i = 0; i < NumEnvs(); ++i) {
    SaveWorld(worlds_[i], w);
    w.I32(decisions_[i]);
  }
  return w.Finish();
}

void OptionEnv::LoadState(std::string_view blob) {
  core::BlobReader in(blob, "miraOPT1", 1, "option env state");
  const std::string inner = in.String();
  if (in.U32() != static_cast<uint32_t>(NumEnvs())) in.Fail("saved with another number of envs");
  std::vector<skills::WorldModel> worlds;
  std::vector<int> decisions;
  for (int i = 0; i < NumEnvs(); ++i) {
    worlds.push_back(LoadWorld(in));
    decisions.push_back(in.I32());
  }
  in.ExpectEnd();
  inner_.LoadState(inner);
  worlds_ = std::move(worlds);
  decisions_ = std::move(decisions);
}

std::vector<skills::Skill> OptionsFromLlm(const experiment::Experiment& x, llm::Client& client,
                                          const std::vector<uint64_t>& levels) {
  const llm::PromptTemplate prompt = OfflineTemplate(x);
  std::unique_ptr<env::MiniGridEnv> probe = MakeSkillEnv(x, "hrl");
  // Each answer's subgoals as skills.
  std::vector<std::vector<skills::Skill>> answers;
  int unusable = 0;
  for (uint64_t level : levels) {
    probe->Reset(level);
    const std::optional<llm::OfflineReply> reply = llm::AskOffline(*probe, level, prompt, client);
    if (!reply) continue;
    std::vector<skills::Skill>& skills = answers.emplace_back();
    for (const std::string& subgoal : reply->answer.subgoals) {
      const auto skill = skills::ParseSkill(subgoal, nullptr);
      if (skill) {
        skills.push_back(*skill);
      } else {
        ++unusable;
      }
    }
  }
  // Whether a skill's colour is part of the option, per skill without its colour: yes when one
  // answer names it in two colours (RedBlueDoors' red and blue doors) or every answer, two or
  // more, names it in the same colour (GoToRedBall's red ball); no when the colour changes
  // with the level (DoorKey's key and door), so that one option serves every level.
  struct Colours {
    std::vector<int> seen;  // every colour named, over all answers
    bool two_in_one_answer = false;
    int answers = 0;
  };
  std::vector<std::pair<skills::Skill, Colours>> by_skill;
  const auto colours_of = [&](const skills::Skill& s) -> Colours& {
    const skills::Skill key = skills::WithoutColour(s);
    for (auto& [k, c] : by_skill) {
      if (k == key) return c;
    }
    return by_skill.emplace_back(key, Colours{}).second;
  };
  for (const std::vector<skills::Skill>& answer : answers) {
    std::vector<std::pair<skills::Skill, int>> first_colour;  // in this answer
    for (const skills::Skill& s : answer) {
      Colours& c = colours_of(s);
      const skills::Skill key = skills::WithoutColour(s);
      auto it = std::find_if(first_colour.begin(), first_colour.end(),
                             [&](const auto& e) { return e.first == key; });
      if (it == first_colour.end()) {
        first_colour.emplace_back(key, s.colour);
        ++c.answers;
      } else if (it->second != s.colour) {
        c.two_in_one_answer = true;
      }
      if (std::find(c.seen.begin(), c.seen.end(), s.colour) == c.seen.end()) {
        c.seen.push_back(s.colour);
      }
    }
  }
  const auto keeps_colour = [&](const skills::Skill& s) {
    const Colours& c = colours_of(s);
    return c.two_in_one_answer || (c.answers >= 2 && c.seen.size() == 1);
  };
  std::vector<skills::Skill> options = {skills::Skill{skills::SkillKind::kExplore, 0, -1}};
  for (const std::vector<skills::Skill>& answer : answers) {
    for (const skills::Skill& s : answer) {
      const skills::Skill option = keeps_colour(s) ? s : skills::WithoutColour(s);
      if (std::find(options.begin(), options.end(), option) == options.end()) {
        options.push_back(option);
      }
    }
  }
  std::sort(options.begin() + 1, options.end(), [](const skills::Skill& a, const skills::Skill& b) {
    return skills::SkillText(a) < skills::SkillText(b);
  });
  if (unusable > 0)
    spdlog::info("hrl: {} subgoal(s) named no skill and define no option", unusable);
  return options;
}

namespace {

constexpr std::string_view kHrlStateMagic = "miraHRL1";
constexpr uint32_t kHrlStateVersion = 1;

nn::ActorCriticSpec HighLevelSpec(const experiment::Experiment& x, int num_actions) {
  nn::ActorCriticSpec spec = ModelSpec(x);
  spec.num_actions = num_actions;
  return spec;
}

std::string OptionsJson(const std::vector<skills::Skill>& options, bool primitives) {
  json j;
  j["format"] = "mira-hrl-options";
  j["version"] = 1;
  json list = json::array();
  for (const skills::Skill& s : options) list.push_back(skills::SkillText(s));
  j["options"] = list;
  j["primitive_actions"] = primitives;
  return j.dump(2) + "\n";
}

// The options of a run folder (hrl/options.json).
std::pair<std::vector<skills::Skill>, bool> ReadOptions(const fs::path& file) {
  const std::string text = core::ReadFile(file);
  const auto fail = [&](const std::string& why) {
    return core::RuntimeError(file.string() + ": " + why);
  };
  if (core::JsonNestingDepth(text) > core::kMaxJsonDepth) throw fail("nested too deeply");
  json j;
  try {
    j = json::parse(text);
  } catch (const std::exception& e) {
    throw fail(std::string("not JSON: ") + e.what());
  }
  if (!j.is_object() || j.value("format", "") != "mira-hrl-options") {
    throw fail("not an hrl options file (\"format\": \"mira-hrl-options\" expected)");
  }
  const auto list = j.find("options");
  if (list == j.end() || !list->is_array() || list->empty()) throw fail("no \"options\" list");
  std::vector<skills::Skill> options;
  for (const json& o : *list) {
    std::string why;
    const auto s = o.is_string() ? skills::ParseSkill(o.get<std::string>(), &why) : std::nullopt;
    if (!s) throw fail("option " + o.dump() + ": " + (why.empty() ? "not a string" : why));
    options.push_back(*s);
  }
  const auto prim = j.find("primitive_actions");
  if (prim == j.end() || !prim->is_boolean()) throw fail("no boolean \"primitive_actions\"");
  return {options, prim->get<bool>()};
}

class HrlMethod final : public Method {
 public:
  explicit HrlMethod(const experiment::Experiment& x)
      : client_(MakeLlmClient(x)),
        primitives_(x.hrl.primitive_actions),
        inner_(MakeVecEnv(x)),
        options_env_(inner_, OptionsFromLlm(x, *client_, OfflineLevels(x)), primitives_,
                     x.hrl.option_steps, x.ppo.gamma),
        agent_(PpoOptionsFrom(x), HighLevelSpec(x, options_env_.NumActions()), options_env_,
               x.seed) {
    std::string names;
    for (const skills::Skill& s : options_env_.Options()) {
      if (!names.empty()) names += ", ";
      names += skills::SkillText(s);
    }
    spdlog::info("hrl: {} option(s): {}{}", options_env_.Options().size(), names,
                 primitives_ ? ", and the primitive actions" : "");
  }

  std::vector<std::string> ExtraColumns() const override {
    std::vector<std::string> c = {"hrl/options", "hrl/decisions", "hrl/option_len_mean",
                                  "hrl/option_fail_frac"};
    for (const auto& name : LlmColumns()) c.push_back(name);
    return c;
  }

  void Begin(const core::RunFolder& run, bool resumed) override {
    client_->SetCallLog(run.LlmCalls(), resumed);
    core::CreateDirectories(run.HrlDir());
    core::WriteFileAtomic(run.HrlOptions(), OptionsJson(options_env_.Options(), primitives_));
  }

  int64_t Iterate(std::vector<env::Episode>& finished, IterationStats& stats) override {
    episodes_.clear();
    const rl::PpoIterationStats s = agent_.Iterate(episodes_, rl::IterationHooks{});
    finished.insert(finished.end(), episodes_.begin(), episodes_.end());
    FillPpoStats(s, stats);
    CheckFinite(s, agent_.Network());
    const OptionEnv::Counts c = options_env_.TakeCounts();
    const double d = static_cast<double>(std::max<int64_t>(c.decisions, 1));
    stats.extra = {static_cast<double>(options_env_.Options().size()),
                   static_cast<double>(c.decisions), static_cast<double>(c.frames) / d,
                   static_cast<double>(c.failed) / d};
    AppendLlmColumns(client_->Counters(), stats.extra);
    return s.frames;
  }

  std::string SaveState() const override {
    core::BlobWriter w(kHrlStateMagic, kHrlStateVersion);
    w.String(OptionsJson(options_env_.Options(), primitives_));
    w.String(agent_.SaveState());
    SaveCounters(client_->Counters(), w);
    return w.Finish();
  }

  void LoadState(std::string_view blob) override {
    core::BlobReader in(blob, kHrlStateMagic, kHrlStateVersion, "HRL state");
    if (in.String() != OptionsJson(options_env_.Options(), primitives_)) {
      in.Fail("saved with other options than the LLM gives now (another teacher or cache?)");
    }
    const std::string agent = in.String();
    const llm::ClientCounters counters = LoadCounters(in);
    in.ExpectEnd();
    agent_.LoadState(agent);
    client_->Counters() = counters;
  }

  const nn::ActorCritic* Policy() const override { return &agent_.Network(); }

 private:
  std::unique_ptr<llm::Client> client_;
  bool primitives_;
  env::VecEnv inner_;
  OptionEnv options_env_;
  rl::PpoAgent agent_;
  std::vector<env::Episode> episodes_;
};

}  // namespace

std::unique_ptr<Method> MakeHrl(const experiment::Experiment& x) {
  MakeSkillEnv(x, "hrl");  // refuses envs without skills
  return std::make_unique<HrlMethod>(x);
}

std::vector<env::Episode> EvaluateHrl(const experiment::Experiment& x, const fs::path& run,
                                      const std::string& policy_blob,
                                      const std::vector<uint64_t>& levels,
                                      const rl::EvalOptions& options) {
  const auto [opts, primitives] = ReadOptions(core::RunFolder(run).HrlOptions());
  const int num_actions =
      static_cast<int>(opts.size()) + (primitives ? env::kNumMiniGridActions : 0);
  nn::ActorCritic net(HighLevelSpec(x, num_actions), 0);
  net.Load(policy_blob);
  const int cap = x.hrl.option_steps;
  const int width = std::min(options.parallel, options.episodes);
  std::vector<skills::WorldModel> worlds(width);
  std::vector<OptionRunner> runners;
  for (int i = 0; i < width; ++i) runners.emplace_back(&opts, cap);
  rl::EvalOptions o = options;
  o.execute = [&](int slot, env::Env& e, int action, bool episode_start) {
    auto& grid = static_cast<env::MiniGridEnv&>(e);
    skills::WorldModel& world = worlds[slot];
    if (episode_start) world.Reset();
    world.Observe(grid, false);
    OptionRunner& runner = runners[slot];
    runner.Start(action, world);
    rl::Executed out;
    for (int a = runner.Next(grid, world); a >= 0; a = runner.Next(grid, world)) {
      const env::StepResult r = grid.Step(a);
      out.reward += r.reward;
      ++out.steps;
      world.Observe(grid, false);
      if (r.terminated || r.truncated) {
        out.terminated = r.terminated;
        out.truncated = r.truncated;
        break;
      }
    }
    return out;
  };
  return rl::Evaluate(net, x.env, x.obs, levels, o);
}

}  // namespace mira::methods
