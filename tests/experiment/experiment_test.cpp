// Resolving an experiment config: env defaults written back and keys an env or method does not
// read left out, names, observation modes, batch checks; one distractor key for every env that has
// distractors (redball's former name hashed as before), and an oracle prior too large to train
// with refused before it is built; the typed sections hold every other key, each read once.
#include "mira/experiment/experiment.h"

#include <catch2/catch.hpp>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "mira/memory/oracle.h"
#include "support/experiment.h"
#include "support/process.h"

using mira::core::ConfigError;
using mira::experiment::Experiment;
using mira::test::LoadExperimentText;
using mira::test::TempDir;

namespace {

std::string ErrorOf(const TempDir& dir, const std::string& yaml,
                    const std::vector<std::string>& sets = {}) {
  try {
    LoadExperimentText(dir, yaml, sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  FAIL("expected a ConfigError");
  return "";
}

}  // namespace

TEST_CASE("env.num_distractors sets the distractors of redball and of distracted_doorkey",
          "[experiment][config]") {
  TempDir dir;
  const Experiment ball =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 2\n");
  CHECK(ball.env.num_distractors == 2);
  const Experiment old_name =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_dists: 2\n");
  CHECK(old_name.env == ball.env);
  CHECK(old_name.config.ToYaml() == ball.config.ToYaml());
  CHECK(LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n").env.num_distractors ==
        7);
  const Experiment ddk = LoadExperimentText(
      dir, "method: random\nenv:\n  name: distracted_doorkey\n  num_distractors: 2\n");
  CHECK(ddk.env.num_distractors == 2);
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 11\n"),
             Catch::Contains(":4:3: key 'env.num_distractors': redball num_distractors must be "
                             "between 0 and 10, got 11"));
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: doorkey\n  num_distractors: 1\n"),
             Catch::Contains("key 'env.num_distractors': does not apply to env 'doorkey'"));
}

TEST_CASE("redball's distractor count is hashed under its former name env.num_dists",
          "[experiment][config]") {
  TempDir dir;
  Experiment ball =
      LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  num_distractors: 2\n");
  // Under its own name the hash would differ from the one redball runs recorded before the
  // rename (core's HashAs test: under the former name it is that one).
  const std::string hash = ball.config.Hash();
  ball.config.HashAs("env.num_distractors", "env.num_distractors");
  CHECK(ball.config.Hash() != hash);
  // distracted_doorkey always had the name.
  Experiment ddk = LoadExperimentText(
      dir, "method: random\nenv:\n  name: distracted_doorkey\n  num_distractors: 2\n");
  const std::string ddk_hash = ddk.config.Hash();
  ddk.config.HashAs("env.num_distractors", "env.num_distractors");
  CHECK(ddk.config.Hash() == ddk_hash);
}

TEST_CASE("an oracle prior over too many levels is refused before it is built, with the numbers",
          "[experiment][config]") {
  TempDir dir;
  const std::string base =
      "method: mira\nenv:\n  name: doorkey\n  size: 5\n  train_levels: {count: 1000000, start: "
      "1000000}\nmemory:\n  oracle_from_stage: 0\n";
  const std::string e = ErrorOf(dir, base);
  CHECK_THAT(e, Catch::Contains(":7:3: key 'memory.oracle_from_stage': 0: an oracle prior over "
                                "the 1000000 levels of env.train_levels would hold about "));
  CHECK_THAT(e, Catch::Contains("more than the 50000") &&
                    Catch::Contains("give env.train_levels at most ") &&
                    Catch::Contains("or set memory.oracle_from_stage: -1"));
  // The same on 64 levels (about 300 segments) is a normal run.
  const Experiment ok = LoadExperimentText(dir, base, {"env.train_levels={count: 64, start: 0}"});
  CHECK(ok.train_levels.size() == 64);
  // Fewer segments per level (a later stage) allow more levels: the limit is on segments.
  const std::vector<uint64_t> some = {0, 1, 2, 3, 4, 5, 6, 7};
  mira::memory::OracleOptions from0, from2;
  from2.from_stage = 2;
  CHECK(mira::memory::EstimateOracleSegments(ok.env, some, from2) <
        mira::memory::EstimateOracleSegments(ok.env, some, from0));
}

TEST_CASE("resolution writes the env's defaults back and leaves out what the env does not read",
          "[experiment][config]") {
  TempDir dir;
  const Experiment dk = LoadExperimentText(dir, "method: random\nenv:\n  name: doorkey\n");
  CHECK(dk.env.size == 8);
  CHECK(dk.env.max_steps == 640);
  CHECK(dk.config.Int("env.size") == 8);
  CHECK(dk.config.Int("env.max_steps") == 640);
  for (const char* key : {"env.rivers", "env.num_distractors", "env.grey", "env.slippery"}) {
    INFO(key);
    CHECK(dk.config.Omitted(key));
  }
  CHECK(dk.obs == mira::env::ObsMode::kSymbolic);  // auto: the env's first mode
  CHECK(dk.config.Str("env.obs") == "symbolic");
  const Experiment lake = LoadExperimentText(dir, "method: random\nenv:\n  name: frozenlake\n");
  CHECK(lake.config.Bool("env.slippery"));
  CHECK(lake.config.Int("env.max_steps") == 200);
  CHECK(lake.obs == mira::env::ObsMode::kIndex);
  CHECK(lake.config.Omitted("env.rivers"));
  const Experiment lava = LoadExperimentText(dir, "method: random\nenv:\n  name: lavacrossing\n");
  CHECK(lava.config.Int("env.rivers") == 1);
  // A value the env refuses is named at its key, with what the env allows.
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: lavacrossing\n  size: 10\n"),
             Catch::Contains("key 'env.size'") && Catch::Contains("9 or 11"));
}

TEST_CASE("an observation mode the env lacks is refused with the modes it offers",
          "[experiment][config]") {
  TempDir dir;
  CHECK_THAT(ErrorOf(dir, "method: random\nenv:\n  name: frozenlake\n  obs: rgb\n"),
             Catch::Contains("key 'env.obs'") &&
                 Catch::Contains("env 'frozenlake' has no 'rgb' observation (it offers: index)"));
  CHECK(LoadExperimentText(dir, "method: random\nenv:\n  name: redball\n  obs: rgb\n").obs ==
        mira::env::ObsMode::kRgb);
}

TEST_CASE("the experiment is named after its file and the variant after its method",
          "[experiment][config]") {
  TempDir dir;
  const Experiment x = LoadExperimentText(dir, "method: ppo\nenv:\n  name: doorkey\n");
  CHECK(x.name == "x");  // x.yaml
  CHECK(x.variant == "ppo");
  CHECK(x.config.Str("experiment") == "x");
  CHECK(mira::experiment::DefaultRunDir(x, "runs") == std::filesystem::path("runs/x/ppo/seed0"));
  const Experiment named = LoadExperimentText(
      dir, "experiment: study\nvariant: v2\nseed: 7\nmethod: ppo\nenv:\n  name: doorkey\n");
  CHECK(mira::experiment::DefaultRunDir(named, "r") == std::filesystem::path("r/study/v2/seed7"));
  CHECK_THAT(
      ErrorOf(dir, "experiment: a/b\nmethod: ppo\nenv:\n  name: doorkey\n"),
      Catch::Contains("key 'experiment'") && Catch::Contains("expected a name of letters, digits"));
  CHECK_THAT(ErrorOf(dir, "variant: ..\nmethod: ppo\nenv:\n  name: doorkey\n"),
             Catch::Contains("key 'variant'"));
}

TEST_CASE("another method's sections are left out of the resolved config", "[experiment][config]") {
  TempDir dir;
  const std::string yaml =
      "method: ppo\nenv:\n  name: doorkey\nmemory:\n  prune_window: 50\nshaping:\n  delta: 0.5\n";
  const Experiment ppo = LoadExperimentText(dir, yaml);
  CHECK(ppo.config.Omitted("memory.prune_window"));
  CHECK(ppo.config.Omitted("shaping.delta"));
  CHECK(ppo.config.Omitted("llm.offline_queries"));
  CHECK_FALSE(ppo.config.Omitted("ppo.learning_rate"));
  const Experiment mira = LoadExperimentText(dir, yaml, {"method=mira"});
  CHECK(mira.config.Int("memory.prune_window") == 50);
  CHECK(mira.config.Float("shaping.delta") == 0.5);
  const Experiment random = LoadExperimentText(dir, yaml, {"method=random"});
  CHECK(random.config.Omitted("ppo.learning_rate"));
  CHECK(random.config.Omitted("model.conv_channels"));
}

TEST_CASE("batch checks: fragments divide among the envs, a minibatch fits in its batch",
          "[experiment][config]") {
  TempDir dir;
  const std::string base = "env:\n  name: doorkey\n  num_envs: 8\ntrain:\n  batch_size: 500\n";
  CHECK_THAT(ErrorOf(dir, "method: ppo\n" + base + "  batch_mode: fragments\n"),
             Catch::Contains("key 'train.batch_size'") &&
                 Catch::Contains("fragments need a multiple of env.num_envs (8), got 500"));
  for (const char* method : {"ppo", "mira"}) {
    INFO(method);
    CHECK_THAT(ErrorOf(dir, std::string("method: ") + method + "\n" + base +
                                "ppo:\n  minibatch_size: 512\n"),
               Catch::Contains("key 'ppo.minibatch_size'") &&
                   Catch::Contains("larger than train.batch_size (500)"));
  }
  // Complete episodes need no multiple; random has no minibatches.
  CHECK(LoadExperimentText(dir, "method: ppo\n" + base).config.Int("train.batch_size") == 500);
  CHECK_NOTHROW(
      LoadExperimentText(dir, "method: random\n" + base + "ppo:\n  minibatch_size: 512\n"));
}

TEST_CASE("the typed sections hold every key but the run's identity and the env's, each once",
          "[experiment][config]") {
  const auto& typed = mira::experiment::TypedKeys();
  std::set<std::string> seen;
  for (const std::string& key : typed) {
    INFO(key);
    CHECK(seen.insert(key).second);  // read once
    const bool schedule = key == "shaping.xi" || key == "shaping.eta";
    CHECK((schedule || mira::experiment::ExperimentSchema().Find(key) != nullptr));
  }
  const auto covered = [&](const std::string& key) {
    for (const char* prefix : {"shaping.xi.", "shaping.eta."}) {
      std::string schedule = prefix;
      schedule.pop_back();  // "shaping.xi"
      if (key.rfind(prefix, 0) == 0) return seen.count(schedule) > 0;
    }
    return seen.count(key) > 0;
  };
  int section_keys = 0;
  for (const auto& spec : mira::experiment::ExperimentSchema().Keys()) {
    INFO(spec.key);
    const bool identity = spec.key == "experiment" || spec.key == "variant" || spec.key == "seed" ||
                          spec.key == "method";
    const bool env = spec.key.rfind("env.", 0) == 0 && spec.key != "env.num_envs";
    if (identity || env || spec.key == "eval.unseen_levels") {
      CHECK_FALSE(covered(spec.key));
      continue;
    }
    CHECK(covered(spec.key));
    ++section_keys;
  }
  CHECK(section_keys > 100);
}

TEST_CASE("the typed sections read every kind of key into its member",
          "[experiment][config]") {
  namespace x = mira::experiment;
  TempDir dir;
  const std::string yaml =
      "method: mira\nenv:\n  name: doorkey\n  num_envs: 4\nmemory:\n  init: priors/g.json\n"
      "llm:\n  api_key_env: MY_KEY\n";
  const Experiment e = LoadExperimentText(dir, yaml,
                                          {"threads=3",
                                           "ppo.epochs=7",
                                           "ppo.lr_schedule=linear",
                                           "ppo.kl_stop=0.04",
                                           "train.batch_mode=fragments",
                                           "train.batch_size=512",
                                           "llm.confidence_unit=value",
                                           "llm.on_miss=error",
                                           "llm.online_trigger_scope=episode",
                                           "llm.profile=wasteful",
                                           "llm.teacher_seed=12345678901",
                                           "llm.cache_mode=read_only",
                                           "llm.provider=replay",
                                           "memory.agent_segments=off",
                                           "memory.frame=level",
                                           "shaping.order=before_normalisation",
                                           "shaping.goal_tokens=entity_colour_phase",
                                           "shaping.alignment=tail",
                                           "model.conv_channels=[8, 16]",
                                           "model.init=torch_ac",
                                           "model.use_direction=false",
                                           "shaping.xi.kind=constant",
                                           "shaping.xi.start=0.2",
                                           "shaping.delta=0.5",
                                           "llm.injection_scope=all_envs",
                                           "eval.greedy=true"});
  CHECK(e.threads == 3);
  CHECK(e.num_envs == 4);
  CHECK(e.ppo.epochs == 7);
  CHECK(e.ppo.lr_schedule == x::LrScheduleKind::kLinear);
  CHECK(e.ppo.kl_stop == 0.04);
  CHECK(e.ppo.minibatch_size == 64);  // the default
  CHECK(e.train.batch_mode == mira::rl::BatchMode::kFragments);
  CHECK(e.train.batch_size == 512);
  CHECK(e.llm.confidence_unit == mira::llm::ConfidenceUnit::kValue);
  CHECK(e.llm.miss_is_error);
  CHECK_FALSE(e.llm.trigger_per_stage);
  CHECK(e.llm.profile == "wasteful");
  CHECK(e.llm.teacher_seed == 12345678901ULL);
  CHECK(e.llm.cache_mode == mira::llm::CacheMode::kReadOnly);
  CHECK(e.llm.provider == x::ProviderKind::kReplay);
  CHECK(e.llm.api_key_env == "MY_KEY");
  CHECK(e.llm.api_key_env_set);
  CHECK(e.llm.injection_scope == mira::llm::InjectionOptions::Scope::kAllEnvs);
  CHECK(e.memory.agent_segments == x::AgentSegments::kOff);
  CHECK(e.memory.frame == mira::memory::Frame::kLevel);
  CHECK(e.shaping.order == x::ShapingOrder::kBeforeNormalisation);
  CHECK(e.shaping.goal_tokens == x::GoalTokens::kEntityColourPhase);
  CHECK(e.shaping.alignment == mira::shaping::Alignment::kTail);
  CHECK(e.shaping.xi.kind == mira::shaping::ScheduleKind::kConstant);
  CHECK(e.shaping.xi.start == 0.2);
  CHECK(e.shaping.delta == 0.5);
  CHECK(e.model.conv_channels == std::vector<int64_t>{8, 16});
  CHECK(e.model.init == mira::nn::ActorCriticSpec::Init::kTorchAc);
  CHECK_FALSE(e.model.use_direction);
  CHECK(e.eval.greedy);
  // memory.init from a config file is relative to that file's folder; from --set, to the
  // working folder.
  CHECK(e.memory.init == dir / "priors/g.json");
  const Experiment set = LoadExperimentText(dir, "method: mira\nenv:\n  name: doorkey\n",
                                            {"memory.init=other/g.json"});
  CHECK(set.memory.init == std::filesystem::path("other/g.json"));
  // A config file given by a relative path that starts with "(" is still a file: the prior is
  // relative to its folder (the file's name is not read as a marker of "no file").
  mira::test::WriteText(dir / "(trial)" / "c.yaml",
                        "method: mira\nenv:\n  name: doorkey\nmemory:\n  init: g.json\n");
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  std::filesystem::path odd_init;
  try {
    odd_init = mira::experiment::LoadExperiment("(trial)/c.yaml", {}).memory.init;
  } catch (...) {
    std::filesystem::current_path(cwd);
    throw;
  }
  std::filesystem::current_path(cwd);
  CHECK(odd_init == std::filesystem::path("(trial)/g.json"));
  CHECK_FALSE(set.llm.api_key_env_set);
  CHECK(set.llm.api_key_env == "OPENAI_API_KEY");
  CHECK(set.llm.trigger_per_stage);
  CHECK(set.memory.agent_segments == x::AgentSegments::kSuccessful);
}
