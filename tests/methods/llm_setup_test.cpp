// The LLM set-up of an experiment's llm.* keys against a real HTTP server on 127.0.0.1: the
// checks `mira train` makes before it opens a run folder, and a replay of an openai run's
// answers keyed by that run's seed; the late (Q5) teacher's settings.
#include "mira/methods/llm_setup.h"

#include <catch2/catch.hpp>
#include <cstdlib>
#include <string>
#include <vector>

#include "methods/baselines/baseline_util.h"
#include "mira/core/error.h"
#include "mira/experiment/methods.h"
#include "support/http_server.h"
#include "support/process.h"

namespace mira::methods {
namespace {

using mira::test::ChatBody;
using mira::test::HttpServer;
using mira::test::TempDir;

std::optional<std::string> AnyAnswer(const std::string& text, std::string*) { return text; }

// LLM-RS (it always asks the LLM) with the openai provider at `server` and `sets` on top.
experiment::Experiment OpenAiExperiment(const TempDir& dir, const HttpServer& server,
                                        std::vector<std::string> sets) {
  sets.insert(sets.begin(), {"llm.provider=openai", "llm.base_url=" + server.BaseUrl(),
                             "llm.model=test-model", "llm.max_retries=0"});
  return test::ExperimentFrom(dir, test::BaselineYaml("llm_rs", "doorkey", 5), sets);
}

TEST_CASE("the LLM set-up check refuses a named key variable that is not set and asks nothing",
          "[methods][llm]") {
  HttpServer server({{200, {}, ChatBody("ok", true)}});
  TempDir dir;
  ::unsetenv("MIRA_SETUP_TEST_UNSET_KEY");
  const experiment::Experiment named =
      OpenAiExperiment(dir, server, {"llm.api_key_env=MIRA_SETUP_TEST_UNSET_KEY"});
  CHECK_THROWS_AS(CheckLlmSetup(named), core::ConfigError);
  CHECK_THROWS_WITH(CheckLlmSetup(named), Catch::Contains("llm.api_key_env") &&
                                              Catch::Contains("MIRA_SETUP_TEST_UNSET_KEY"));
  CHECK_THROWS_AS(MakeLlmClient(named), core::ConfigError);
  CHECK(server.Requests().empty());
  // The default variable, not named: a loopback server needs no key.
  const experiment::Experiment unnamed = OpenAiExperiment(dir, server, {});
  CHECK_NOTHROW(CheckLlmSetup(unnamed));
  // A method that asks no LLM is not checked.
  const experiment::Experiment ppo =
      test::ExperimentFrom(dir, test::BaselineYaml("ppo", "doorkey", 5));
  CHECK_FALSE(experiment::AsksLlm(ppo));
  CHECK_NOTHROW(CheckLlmSetup(ppo));
  // A template file the config names must exist.
  const experiment::Experiment missing =
      OpenAiExperiment(dir, server, {"llm.plan_prompt=" + (dir / "no-such-prompt.txt").string()});
  CHECK_THROWS_AS(CheckLlmSetup(missing), core::ConfigError);
  CHECK(server.Requests().empty());
}

TEST_CASE("the late teacher is the switch settings' and the first teacher keeps its own",
          "[methods][llm]") {
  TempDir dir;
  const experiment::Experiment x = test::ExperimentFrom(
      dir, test::BaselineYaml("llm_rs", "doorkey", 5),
      {"llm.profile=accurate_segmented", "llm.wrong_action_rate=0.1", "llm.screening=false",
       "llm.switch_profile=unreliable", "llm.switch_wrong_action_rate=1",
       "llm.switch_screening=true", "llm.switch_confident=false", "llm.cache_mode=off"});
  const experiment::Experiment late = LateTeacher(x);
  CHECK(late.llm.profile == "unreliable");
  CHECK(late.llm.wrong_action_rate == 1.0);
  CHECK(late.llm.screening);
  CHECK_FALSE(late.llm.confident);
  CHECK(x.llm.profile == "accurate_segmented");
  CHECK(x.llm.wrong_action_rate == 0.1);
  CHECK_FALSE(x.llm.screening);
  CHECK(x.llm.confident);
  // The teachers the two clients ask name their profile and error rate.
  const llm::ChatRequest probe;
  const std::string first = MakeLlmClient(x)->GetProvider().Identity(probe);
  const std::string second = MakeLlmClient(late)->GetProvider().Identity(probe);
  INFO(first << " / " << second);
  CHECK(first.rfind("simulated:accurate_segmented:w0.1:", 0) == 0);
  CHECK(second.rfind("simulated:unreliable:w1:", 0) == 0);
}

TEST_CASE("a cache folder that cannot be made is named by its key before anything is asked",
          "[methods][llm]") {
  HttpServer server({{200, {}, ChatBody("ok", true)}});
  TempDir dir;
  test::WriteText(dir / "a-file", "not a folder");
  const experiment::Experiment bad = OpenAiExperiment(
      dir, server,
      {"llm.cache_dir=" + (dir / "a-file" / "cache").string(), "llm.cache_mode=read_write"});
  CHECK_THROWS_AS(CheckLlmSetup(bad), core::ConfigError);
  CHECK_THROWS_WITH(CheckLlmSetup(bad), Catch::Contains("llm.cache_dir") &&
                                            Catch::Contains("a-file") &&
                                            Catch::Contains("llm.cache_mode: off"));
  CHECK_THROWS_AS(MakeLlmClient(bad), core::ConfigError);
  CHECK(server.Requests().empty());
  // Read-only and off make nothing and need nothing written.
  CHECK_NOTHROW(CheckLlmSetup(OpenAiExperiment(
      dir, server,
      {"llm.cache_dir=" + (dir / "a-file" / "cache").string(), "llm.cache_mode=read_only"})));
  CHECK_NOTHROW(CheckLlmSetup(OpenAiExperiment(
      dir, server,
      {"llm.cache_dir=" + (dir / "a-file" / "cache").string(), "llm.cache_mode=off"})));
}

TEST_CASE("a replay of openai answers finds them under the seed of the run that asked them",
          "[methods][llm]") {
  HttpServer server({{200, {}, ChatBody("the answer", true)}});
  TempDir dir;
  const std::string cache = "llm.cache_dir=" + (dir / "cache").string();
  const std::vector<std::string> cached = {"llm.cache_mode=read_write", cache};
  auto asker = MakeLlmClient(OpenAiExperiment(dir, server, cached));
  REQUIRE(asker->Ask("question", "hash", false, AnyAnswer).accepted);
  REQUIRE(server.Requests().size() == 1);
  const auto replay = [&](const std::string& seed) {
    std::vector<std::string> sets = cached;
    sets.insert(sets.end(), {"llm.provider=replay", "llm.replay_of=openai", "seed=" + seed});
    return MakeLlmClient(OpenAiExperiment(dir, server, sets));
  };
  // The same run seed (BaselineYaml's 5): the answer, from the cache.
  auto same = replay("5");
  const auto replayed = same->Ask("question", "hash", false, AnyAnswer);
  CHECK(replayed.accepted);
  CHECK(replayed.text == "the answer");
  CHECK(same->Counters().cache_hits == 1);
  // Another run seed asked other samples: none in the cache.
  auto other = replay("6");
  const auto missed = other->Ask("question", "hash", false, AnyAnswer);
  CHECK_FALSE(missed.accepted);
  CHECK_THAT(missed.reason, Catch::Contains("not in the cache"));
  CHECK(server.Requests().size() == 1);
}

}  // namespace
}  // namespace mira::methods
