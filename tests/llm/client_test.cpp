// The LLM client against a scripted provider: screening by token confidence at τ, k-sample
// agreement when log-probabilities are missing, screening off, provider failures counted and
// never thrown, the cache answering repeated questions, and one log line per request.
#include "mira/llm/client.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mira/core/error.h"
#include "support/process.h"

namespace mira::llm {
namespace {

namespace fs = std::filesystem;
using mira::test::Lines;
using mira::test::ReadText;
using mira::test::TempDir;
using nlohmann::json;

// What the scripted provider saw, shared with the test (the client owns the provider).
struct ProviderLog {
  int calls = 0;
  std::vector<ChatRequest> requests;
};

// One scripted completion for a sample: its text and, when p > 0, one answer token of
// probability p between two punctuation tokens (which screening leaves out).
struct Scripted {
  std::string text;
  double p = 0.0;                // 0 = no log-probabilities
  bool fail = false;             // the request fails
  bool no_choices = false;       // the response has no choices
  bool always_logprobs = false;  // log-probabilities even when the request asks for none
};

class FakeProvider final : public Provider {
 public:
  FakeProvider(std::shared_ptr<ProviderLog> log, std::map<uint64_t, Scripted> by_sample,
               std::string name = "fake")
      : log_(std::move(log)), by_sample_(std::move(by_sample)), name_(std::move(name)) {}
  std::string Name() const override { return name_; }
  std::string Identity(const ChatRequest&) const override { return "fake:scripted"; }
  std::optional<ChatResponse> Complete(const ChatRequest& request, ProviderError* error) override {
    ++log_->calls;
    log_->requests.push_back(request);
    const auto it = by_sample_.find(request.seed);
    const Scripted s = it == by_sample_.end() ? by_sample_.rbegin()->second : it->second;
    if (s.fail) {
      error->message = "HTTP 503 from the scripted server";
      error->retryable = true;
      return std::nullopt;
    }
    ChatResponse r;
    r.served_model = "fake-model-1";
    r.prompt_tokens = 10;
    r.completion_tokens = 3;
    r.latency_ms = 5.0;
    if (s.no_choices) return r;
    Choice c;
    c.text = s.text;
    c.finish_reason = "stop";
    if (s.p > 0.0 && (request.logprobs || s.always_logprobs)) {
      c.tokens = {"{\"", s.text, "\"}"};
      c.logprobs = {std::log(0.2), std::log(s.p), std::log(0.3)};
    }
    r.choices.push_back(c);
    return r;
  }

 private:
  std::shared_ptr<ProviderLog> log_;
  std::map<uint64_t, Scripted> by_sample_;
  std::string name_;
};

// Answers "ok:<x>" parse, to the canonical form "<x>"; anything else does not.
std::optional<std::string> OkCanonical(const std::string& text, std::string* why) {
  if (text.rfind("ok:", 0) == 0) return text.substr(3);
  *why = "not an ok answer";
  return std::nullopt;
}

const std::string kHash = "template-hash-1";

struct Setup {
  std::shared_ptr<ProviderLog> log = std::make_shared<ProviderLog>();
  std::unique_ptr<Client> client;
};

Setup Make(std::map<uint64_t, Scripted> script, ClientOptions options = {},
           std::optional<ResponseCache> cache = std::nullopt, const std::string& name = "fake") {
  Setup s;
  s.client = std::make_unique<Client>(
      std::make_unique<FakeProvider>(s.log, std::move(script), name), std::move(cache), options);
  return s;
}

Screened Ask(Client& c, const std::string& prompt = "Solve level 1.", bool online = false,
             const std::string& hash = kHash) {
  Screened out;
  REQUIRE_NOTHROW(out = c.Ask(prompt, hash, online, OkCanonical));
  return out;
}

TEST_CASE("TokenConfidence is the geometric mean over tokens with a letter or digit",
          "[llm][client]") {
  Choice c;
  CHECK_FALSE(TokenConfidence(c).has_value());  // no log-probabilities
  c.tokens = {"{", "forward", "\"", "left", "}", "2"};
  c.logprobs = {std::log(0.01), std::log(0.9),  std::log(0.01),
                std::log(0.4),  std::log(0.01), std::log(0.5)};
  const auto conf = TokenConfidence(c);
  REQUIRE(conf);
  CHECK(*conf == Approx(std::cbrt(0.9 * 0.4 * 0.5)));
  // Only punctuation: nothing to judge.
  c.tokens = {"{", "}", "\", \""};
  c.logprobs = {-1.0, -1.0, -1.0};
  CHECK_FALSE(TokenConfidence(c).has_value());
  // Tokens and log-probabilities out of step: none.
  c.tokens = {"a", "b"};
  c.logprobs = {-0.1};
  CHECK_FALSE(TokenConfidence(c).has_value());
  // Log-probabilities above 0 count as certainty; non-finite ones are skipped.
  c.tokens = {"a", "b", "c"};
  c.logprobs = {0.5, std::log(0.25), -INFINITY};
  REQUIRE(TokenConfidence(c));
  CHECK(*TokenConfidence(c) == Approx(0.5));
  c.logprobs = {NAN, std::log(0.8), std::log(0.8)};
  CHECK(*TokenConfidence(c) == Approx(0.8));
}

// A choice whose tokens spell `parts` in order, token k with probability p[k].
Choice Spelled(const std::vector<std::string>& parts, const std::vector<double>& p) {
  Choice c;
  for (size_t k = 0; k < parts.size(); ++k) {
    c.text += parts[k];
    c.tokens.push_back(parts[k]);
    c.logprobs.push_back(std::log(p[k]));
  }
  return c;
}

TEST_CASE("WeakestValueConfidence is the lowest geometric mean over the quoted values",
          "[llm][client]") {
  // {"plan": ["go to key", "open door"]}: the second step unsure.
  const Choice c =
      Spelled({"{\"", "plan", "\": [\"", "go", " to", " key", "\", \"", "open", " door", "\"]}"},
              {0.5, 0.9, 0.5, 0.8, 0.8, 0.8, 0.5, 0.3, 0.2, 0.5});
  // Per value: "plan" 0.9; "go to key" 0.8; "open door" sqrt(0.3 * 0.2). The completion's
  // geometric mean over its six answer tokens is higher than the weakest value.
  const double weakest = std::sqrt(0.3 * 0.2);
  REQUIRE(WeakestValueConfidence(c));
  CHECK(*WeakestValueConfidence(c) == Approx(weakest));
  REQUIRE(TokenConfidence(c));
  CHECK(*TokenConfidence(c) == Approx(std::pow(0.9 * 0.8 * 0.8 * 0.8 * 0.3 * 0.2, 1.0 / 6)));
  CHECK(*TokenConfidence(c) > 0.5);
  CHECK(*ScreeningConfidence(c, ConfidenceUnit::kValue) == Approx(weakest));
  CHECK(*ScreeningConfidence(c, ConfidenceUnit::kCompletion) == Approx(*TokenConfidence(c)));

  // A token that runs across a value's closing quote counts for that value (and an escaped
  // quote stays inside its value).
  const Choice across =
      Spelled({"[\"", "a\\\"b", "x\",", " \"", "y", "\"]"}, {0.5, 0.9, 0.4, 0.5, 0.7, 0.5});
  // ["a\"bx", "y"]: the values "a\"bx" (tokens a\"b and x", at 0.9 and 0.4) and "y" (0.7).
  REQUIRE(WeakestValueConfidence(across));
  CHECK(*WeakestValueConfidence(across) == Approx(std::sqrt(0.9 * 0.4)));

  // No quoted value with an answer token, tokens that do not spell the text, no
  // log-probabilities: no value confidence, and the value unit falls back to the completion.
  const Choice bare = Spelled({"[", "1", ", ", "2", "]"}, {0.5, 0.4, 0.5, 0.9, 0.5});
  CHECK_FALSE(WeakestValueConfidence(bare));
  CHECK(*ScreeningConfidence(bare, ConfidenceUnit::kValue) == Approx(std::sqrt(0.4 * 0.9)));
  Choice respelled = c;
  respelled.text = "{\"plan\": [\"go to key\"]}";
  CHECK_FALSE(WeakestValueConfidence(respelled));
  Choice none = c;
  none.logprobs.clear();
  CHECK_FALSE(WeakestValueConfidence(none));
  CHECK_FALSE(ScreeningConfidence(none, ConfidenceUnit::kValue));
}

// Answers a JSON plan of two steps, the second written with probability `p2` (the rest 0.95).
class PlanProvider final : public Provider {
 public:
  explicit PlanProvider(double p2) : p2_(p2) {}
  std::string Name() const override { return "plan"; }
  std::string Identity(const ChatRequest&) const override { return "plan:scripted"; }
  std::optional<ChatResponse> Complete(const ChatRequest&, ProviderError*) override {
    ChatResponse r;
    r.choices.push_back(
        Spelled({"{\"", "plan", "\": [\"", "go", " to", " the", " key", "\", \"", "open", "\"]}"},
                {0.99, 0.95, 0.99, 0.95, 0.95, 0.95, 0.95, 0.99, p2_, 0.99}));
    r.choices.back().finish_reason = "stop";
    return r;
  }

 private:
  double p2_;
};

TEST_CASE("the value unit screens out a plan with one unsure step that the completion passes",
          "[llm][client][screening]") {
  const auto plan = [](const std::string& text, std::string*) -> std::optional<std::string> {
    return text;
  };
  for (const double p2 : {0.3, 0.9}) {
    INFO("p2 = " << p2);
    ClientOptions completion;
    ClientOptions value;
    value.confidence_unit = ConfidenceUnit::kValue;
    Client by_completion(std::make_unique<PlanProvider>(p2), std::nullopt, completion);
    Client by_value(std::make_unique<PlanProvider>(p2), std::nullopt, value);
    const Screened a = by_completion.Ask("plan?", kHash, true, plan);
    const Screened b = by_value.Ask("plan?", kHash, true, plan);
    // Five answer tokens at 0.95 and one at p2 (0.3: 0.78 over the completion).
    CHECK(a.accepted);
    CHECK(a.confidence == Approx(std::pow(std::pow(0.95, 5) * p2, 1.0 / 6)));
    CHECK(b.accepted == (p2 >= 0.65));
    CHECK(b.confidence == Approx(std::min(0.95, p2)));
    if (!b.accepted) CHECK_THAT(b.reason, Catch::Contains("below tau"));
  }
}

TEST_CASE("token confidence just above tau passes and just below fails", "[llm][client]") {
  ClientOptions o;
  o.tau = 0.65;
  for (const auto& [p, pass] : std::vector<std::pair<double, bool>>{
           {0.6501, true}, {0.66, true}, {0.99, true}, {0.6499, false}, {0.3, false}}) {
    INFO("p = " << p);
    Setup s = Make({{0, {"ok:A", p}}}, o);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted == pass);
    CHECK(r.confidence == Approx(p));
    CHECK(r.text == "ok:A");
    if (!pass) CHECK_THAT(r.reason, Catch::Contains("below tau"));
    if (pass) CHECK(r.reason.empty());
    CHECK(s.log->calls == 1);  // log-probabilities: one completion is enough
    CHECK(s.client->Counters().completions == 1);
    CHECK(s.client->Counters().screened_out == (pass ? 0 : 1));
    CHECK(s.client->Counters().queries_offline == 1);
  }
  // Another tau moves the line.
  ClientOptions strict;
  strict.tau = 0.95;
  Setup s = Make({{0, {"ok:A", 0.9}}}, strict);
  CHECK_FALSE(Ask(*s.client).accepted);
}

TEST_CASE("token confidence exactly at tau passes", "[llm][client][screening]") {
  // One answer token of probability p has the confidence exp(ln p / 1). With tau computed the
  // same way the confidence equals tau to the last bit, and "at least tau" accepts it.
  for (const double p : {0.65, 0.5, 0.9}) {
    INFO("p = " << p);
    ClientOptions o;
    o.tau = std::exp(std::log(p));
    Setup s = Make({{0, {"ok:A", p}}}, o);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.confidence == o.tau);
    CHECK(r.reason.empty());
    CHECK(s.client->Counters().screened_out == 0);
    // The next double above tau refuses it.
    ClientOptions above = o;
    above.tau = std::nextafter(o.tau, 1.0);
    Setup t = Make({{0, {"ok:A", p}}}, above);
    CHECK_FALSE(Ask(*t.client).accepted);
  }
  // Certainty (ln 1 = 0, exp 0 = 1 exactly) at tau 1.
  ClientOptions one;
  one.tau = 1.0;
  Setup s = Make({{0, {"ok:A", 1.0}}}, one);
  CHECK(Ask(*s.client).accepted);
}

TEST_CASE("agreement exactly at the threshold passes and just under it fails",
          "[llm][client][screening]") {
  // 2 of 3 is 2/3; a threshold written with 12 digits (0.666666666667, 3e-13 above 2/3) is
  // meant as 2/3 and accepts it; one 1e-6 above 2/3 refuses it.
  const std::map<uint64_t, Scripted> two_of_three = {{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:B"}}};
  ClientOptions rounded;
  rounded.agreement = 0.666666666667;
  Setup s = Make(two_of_three, rounded);
  const Screened r = Ask(*s.client);
  CHECK(r.accepted);
  CHECK(r.confidence == 2.0 / 3.0);
  ClientOptions stricter;
  stricter.agreement = 2.0 / 3.0 + 1e-6;
  Setup t = Make(two_of_three, stricter);
  const Screened refused = Ask(*t.client);
  CHECK_FALSE(refused.accepted);
  CHECK_THAT(refused.reason, Catch::Contains("agreement"));
  CHECK(t.client->Counters().screened_out == 1);
  // 2 of 4 at exactly 1/2.
  ClientOptions half;
  half.samples = 4;
  half.agreement = 0.5;
  Setup h = Make({{0, {"ok:A"}}, {1, {"ok:B"}}, {2, {"ok:A"}}, {3, {"ok:C"}}}, half);
  const Screened at_half = Ask(*h.client);
  CHECK(at_half.accepted);
  CHECK(at_half.confidence == 0.5);
}

// AskSamples with OkCanonical as the parser; each sample is its own request (seed = index).
std::vector<std::string> AskSamples(Client& c, int n, const std::string& prompt = "Plan level 1.") {
  std::vector<std::string> out;
  REQUIRE_NOTHROW(out = c.AskSamples(prompt, kHash, false, n, OkCanonical));
  return out;
}

json LastLogLine(const fs::path& path) {
  const std::vector<std::string> lines = Lines(ReadText(path));
  REQUIRE_FALSE(lines.empty());
  REQUIRE(json::accept(lines.back()));
  return json::parse(lines.back());
}

TEST_CASE("AskSamples with log-probabilities keeps the samples at or above tau",
          "[llm][client][samples]") {
  TempDir dir;
  ClientOptions o;
  o.tau = std::exp(std::log(0.65));  // sample 2's confidence exactly
  // Samples 0 and 2 reach tau (0.9, exactly tau); 1 and 3 do not (0.3, 0.64); 4 is confident
  // but does not parse.
  const std::map<uint64_t, Scripted> script = {{0, {"ok:A", 0.9}},
                                               {1, {"ok:B", 0.3}},
                                               {2, {"ok:C", 0.65}},
                                               {3, {"ok:D", 0.64}},
                                               {4, {"garbage", 0.99}}};
  SECTION("screening on: two kept, two below tau, one unparsable") {
    Setup s = Make(script, o);
    s.client->SetCallLog(dir / "calls.jsonl");
    const std::vector<std::string> kept = AskSamples(*s.client, 5);
    CHECK(kept == std::vector<std::string>{"ok:A", "ok:C"});
    CHECK(s.log->calls == 5);
    for (uint64_t k = 0; k < 5; ++k) CHECK(s.log->requests[k].seed == k);
    CHECK(s.client->Counters().queries_offline == 1);
    CHECK(s.client->Counters().completions == 5);
    CHECK(s.client->Counters().screened_out == 0);
    const json line = LastLogLine(dir / "calls.jsonl");
    CHECK(line["result"] == "accepted");
    CHECK(line["samples"] == 5);
    CHECK(line["usable"] == 2);
    CHECK(line["low_confidence"] == 2);
    CHECK(line["completions"] == 5);
    CHECK_FALSE(line.contains("reason"));
  }
  SECTION("screening off: every parsable sample is kept") {
    ClientOptions off = o;
    off.screening = false;
    Setup s = Make(script, off);
    s.client->SetCallLog(dir / "calls.jsonl");
    const std::vector<std::string> kept = AskSamples(*s.client, 5);
    CHECK(kept == std::vector<std::string>{"ok:A", "ok:B", "ok:C", "ok:D"});
    CHECK(s.client->Counters().screened_out == 0);
    const json line = LastLogLine(dir / "calls.jsonl");
    CHECK(line["result"] == "accepted");
    CHECK(line["usable"] == 4);
    CHECK_FALSE(line.contains("low_confidence"));
  }
  SECTION("every sample below tau: the question is screened out") {
    Setup s = Make({{0, {"ok:A", 0.3}}, {1, {"ok:B", 0.64}}, {2, {"ok:C", 0.1}}}, o);
    s.client->SetCallLog(dir / "calls.jsonl");
    CHECK(AskSamples(*s.client, 3).empty());
    CHECK(s.client->Counters().screened_out == 1);
    const json line = LastLogLine(dir / "calls.jsonl");
    CHECK(line["result"] == "screened_out");
    CHECK(line["usable"] == 0);
    CHECK(line["low_confidence"] == 3);
    CHECK(line["reason"] == "too few usable samples");
  }
  SECTION("one sample above tau is enough") {
    // Token confidences screen each sample; no share of the n is needed then.
    Setup s = Make({{0, {"ok:A", 0.3}}, {1, {"ok:B", 0.3}}, {2, {"ok:C", 0.95}}}, o);
    CHECK(AskSamples(*s.client, 3) == std::vector<std::string>{"ok:C"});
    CHECK(s.client->Counters().screened_out == 0);
  }
}

TEST_CASE("AskSamples without log-probabilities needs agreement's share of usable samples",
          "[llm][client][samples]") {
  TempDir dir;
  ClientOptions o;  // agreement 2/3
  SECTION("2 of 3 usable: kept") {
    Setup s = Make({{0, {"ok:A"}}, {1, {"no"}}, {2, {"ok:B"}}}, o);
    CHECK(AskSamples(*s.client, 3) == std::vector<std::string>{"ok:A", "ok:B"});
    CHECK(s.client->Counters().screened_out == 0);
  }
  SECTION("1 of 3 usable: nothing kept, screened out with the parser's reason") {
    Setup s = Make({{0, {"no"}}, {1, {"ok:A"}}, {2, {"no"}}}, o);
    s.client->SetCallLog(dir / "calls.jsonl");
    CHECK(AskSamples(*s.client, 3).empty());
    CHECK(s.client->Counters().screened_out == 1);
    const json line = LastLogLine(dir / "calls.jsonl");
    CHECK(line["result"] == "screened_out");
    CHECK(line["usable"] == 0);
    CHECK(line["reason"] == "not an ok answer");
  }
  SECTION("screening off: 1 of 3 usable is kept") {
    ClientOptions off = o;
    off.screening = false;
    Setup s = Make({{0, {"no"}}, {1, {"ok:A"}}, {2, {"no"}}}, off);
    CHECK(AskSamples(*s.client, 3) == std::vector<std::string>{"ok:A"});
    CHECK(s.client->Counters().screened_out == 0);
  }
  SECTION("logprobs off ignores low token probabilities and counts the share") {
    ClientOptions no_lp = o;
    no_lp.logprobs = LogprobsMode::kOff;
    // The server sends log-probabilities unasked (as a cache filled with them would).
    Scripted a{"ok:A", 0.1}, b{"ok:B", 0.1}, bad{"no", 0.1};
    a.always_logprobs = b.always_logprobs = bad.always_logprobs = true;
    Setup s = Make({{0, a}, {1, b}, {2, bad}}, no_lp);
    CHECK(AskSamples(*s.client, 3) == std::vector<std::string>{"ok:A", "ok:B"});
    for (const ChatRequest& req : s.log->requests) CHECK_FALSE(req.logprobs);
    CHECK(s.client->Counters().screened_out == 0);
    // 1 of 3 usable is too few then.
    Setup one = Make({{0, a}, {1, bad}, {2, bad}}, no_lp);
    CHECK(AskSamples(*one.client, 3).empty());
  }
  SECTION("a failed sample is not usable and is counted") {
    Scripted fail;
    fail.fail = true;
    Setup s = Make({{0, {"ok:A"}}, {1, fail}, {2, fail}}, o);
    CHECK(AskSamples(*s.client, 3).empty());
    CHECK(s.client->Counters().errors == 2);
    CHECK(s.client->Counters().screened_out == 1);
  }
}

TEST_CASE("a confident answer that does not parse fails screening with the parser's reason",
          "[llm][client]") {
  Setup s = Make({{0, {"I think you should go left.", 0.99}}});
  const Screened r = Ask(*s.client);
  CHECK_FALSE(r.accepted);
  CHECK(r.reason == "not an ok answer");
  CHECK(s.client->Counters().screened_out == 1);
}

TEST_CASE("without log-probabilities 2 of 3 agreeing samples pass at 2/3 and 1 of 3 fails",
          "[llm][client]") {
  ClientOptions o;  // samples 3, agreement 2/3
  SECTION("two of three agree") {
    Setup s = Make({{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:B"}}}, o);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.confidence == Approx(2.0 / 3.0));
    CHECK(r.text == "ok:A");
    CHECK(s.log->calls == 3);
    CHECK(s.client->Counters().completions == 3);
    CHECK(s.client->Counters().screened_out == 0);
    // Each sample is its own request (n = 1) with its own seed.
    REQUIRE(s.log->requests.size() == 3);
    for (uint64_t k = 0; k < 3; ++k) {
      CHECK(s.log->requests[k].seed == k);
      CHECK(s.log->requests[k].n == 1);
    }
  }
  SECTION("the first sample is the odd one out") {
    Setup s = Make({{0, {"ok:B"}}, {1, {"ok:A"}}, {2, {"ok:A"}}}, o);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.text == "ok:A");
  }
  SECTION("an unparsable sample does not vote") {
    Setup s = Make({{0, {"garbage"}}, {1, {"ok:A"}}, {2, {"ok:A"}}}, o);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.confidence == Approx(2.0 / 3.0));
    CHECK(r.text == "ok:A");
  }
  SECTION("one of three agrees") {
    Setup s = Make({{0, {"ok:A"}}, {1, {"ok:B"}}, {2, {"ok:C"}}}, o);
    const Screened r = Ask(*s.client);
    CHECK_FALSE(r.accepted);
    CHECK(r.confidence == Approx(1.0 / 3.0));
    CHECK_THAT(r.reason, Catch::Contains("agreement"));
    CHECK(s.client->Counters().screened_out == 1);
  }
  SECTION("one parsable sample of three") {
    Setup s = Make({{0, {"ok:A"}}, {1, {"no"}}, {2, {"no"}}}, o);
    CHECK_FALSE(Ask(*s.client).accepted);
  }
  SECTION("nothing parses") {
    Setup s = Make({{0, {"no"}}, {1, {"no"}}, {2, {"no"}}}, o);
    const Screened r = Ask(*s.client);
    CHECK_FALSE(r.accepted);
    CHECK(r.confidence == 0.0);
    CHECK(r.reason == "not an ok answer");
  }
  SECTION("a stricter threshold refuses two of three") {
    ClientOptions all = o;
    all.agreement = 1.0;
    Setup s = Make({{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:B"}}}, all);
    CHECK_FALSE(Ask(*s.client).accepted);
    Setup unanimous = Make({{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:A"}}}, all);
    const Screened r = Ask(*unanimous.client);
    CHECK(r.accepted);
    CHECK(r.confidence == Approx(1.0));
  }
  SECTION("k = 5 with 3 agreeing passes at 0.6") {
    ClientOptions five = o;
    five.samples = 5;
    five.agreement = 0.6;
    Setup s =
        Make({{0, {"ok:A"}}, {1, {"ok:B"}}, {2, {"ok:A"}}, {3, {"ok:C"}}, {4, {"ok:A"}}}, five);
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.confidence == Approx(0.6));
    CHECK(s.log->calls == 5);
  }
}

TEST_CASE("logprobs off asks k samples even from a provider that has log-probabilities",
          "[llm][client]") {
  ClientOptions o;
  o.logprobs = LogprobsMode::kOff;
  Setup s = Make({{0, {"ok:A", 0.99}}, {1, {"ok:A", 0.99}}, {2, {"ok:B", 0.99}}}, o);
  const Screened r = Ask(*s.client);
  CHECK(r.accepted);
  CHECK(r.confidence == Approx(2.0 / 3.0));
  CHECK(s.log->calls == 3);
  for (const ChatRequest& req : s.log->requests) CHECK_FALSE(req.logprobs);
  // Low token probabilities do not matter then.
  Setup low = Make({{0, {"ok:A", 0.1}}, {1, {"ok:A", 0.1}}, {2, {"ok:A", 0.1}}}, o);
  CHECK(Ask(*low.client).accepted);
}

TEST_CASE("with screening off any parsable answer is accepted at full confidence",
          "[llm][client]") {
  ClientOptions o;
  o.screening = false;
  Setup s = Make({{0, {"ok:A", 0.05}}}, o);
  const Screened r = Ask(*s.client);
  CHECK(r.accepted);
  CHECK(r.confidence == 1.0);
  CHECK(r.text == "ok:A");
  CHECK(s.log->calls == 1);
  // Without log-probabilities too: one sample, no agreement needed.
  Setup plain = Make({{0, {"ok:A"}}, {1, {"ok:B"}}, {2, {"ok:C"}}}, o);
  CHECK(Ask(*plain.client).accepted);
  CHECK(plain.log->calls == 1);
  // An unparsable answer still fails.
  Setup bad = Make({{0, {"nonsense", 0.99}}}, o);
  const Screened b = Ask(*bad.client);
  CHECK_FALSE(b.accepted);
  CHECK(b.reason == "not an ok answer");
  CHECK(bad.client->Counters().screened_out == 1);
}

TEST_CASE("provider failures are counted and screened out, never thrown", "[llm][client]") {
  SECTION("a failed request") {
    Scripted fail;
    fail.fail = true;
    Setup s = Make({{0, fail}});
    const Screened r = Ask(*s.client);
    CHECK_FALSE(r.accepted);
    CHECK_THAT(r.reason, Catch::Contains("HTTP 503"));
    CHECK(s.client->Counters().errors == 1);
    CHECK(s.client->Counters().screened_out == 1);
    CHECK(s.client->Counters().completions == 0);
    CHECK(s.client->Counters().latencies_ms.empty());
    // The next question is asked again (and fails again), still without throwing.
    CHECK_FALSE(Ask(*s.client, "another").accepted);
    CHECK(s.client->Counters().errors == 2);
    CHECK(s.client->Counters().queries_offline == 2);
  }
  SECTION("a response without choices") {
    Scripted empty;
    empty.no_choices = true;
    Setup s = Make({{0, empty}});
    const Screened r = Ask(*s.client);
    CHECK_FALSE(r.accepted);
    CHECK_THAT(r.reason, Catch::Contains("no choices"));
    CHECK(s.client->Counters().errors == 1);
  }
  SECTION("a failed sample among agreeing ones") {
    Scripted fail;
    fail.fail = true;
    Setup s = Make({{0, {"ok:A"}}, {1, fail}, {2, {"ok:A"}}});
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.confidence == Approx(2.0 / 3.0));
    CHECK(s.client->Counters().errors == 1);
    CHECK(s.client->Counters().completions == 2);
  }
  SECTION("failed samples leave too few to agree") {
    Scripted fail;
    fail.fail = true;
    Setup s = Make({{0, {"ok:A"}}, {1, fail}, {2, fail}});
    CHECK_FALSE(Ask(*s.client).accepted);
    CHECK(s.client->Counters().errors == 2);
  }
}

TEST_CASE("counters add up tokens and provider latencies", "[llm][client]") {
  Setup s = Make({{0, {"ok:A", 0.9}}});
  Ask(*s.client, "one");
  Ask(*s.client, "two", true);
  const ClientCounters& c = s.client->Counters();
  CHECK(c.queries_offline == 1);
  CHECK(c.queries_online == 1);
  CHECK(c.completions == 2);
  CHECK(c.tokens_in == 20);
  CHECK(c.tokens_out == 6);
  CHECK(c.latencies_ms == std::vector<double>{5.0, 5.0});
  CHECK(c.cache_hits == 0);
  CHECK(s.client->GetProvider().Name() == "fake");
}

TEST_CASE("a second identical question is served by the cache without the provider",
          "[llm][client]") {
  TempDir dir;
  const auto cache = [&] { return ResponseCache(dir / "cache", CacheMode::kReadWrite); };
  Setup s = Make({{0, {"ok:A", 0.9}}}, {}, cache());
  const Screened first = Ask(*s.client);
  REQUIRE(first.accepted);
  CHECK(s.log->calls == 1);
  CHECK(s.client->Counters().cache_hits == 0);
  const Screened second = Ask(*s.client);
  CHECK(s.log->calls == 1);  // zero provider calls
  CHECK(second.accepted);
  CHECK(second.text == first.text);
  CHECK(second.confidence == Approx(first.confidence));  // log-probabilities were stored
  CHECK(s.client->Counters().cache_hits == 1);
  CHECK(s.client->Counters().completions == 2);
  CHECK(s.client->Counters().queries_offline == 2);
  CHECK(s.client->Counters().latencies_ms.size() == 1);  // cache hits have no latency
  // Another client on the same folder (another run) asks nothing either.
  Setup other = Make({{0, {"ok:B", 0.9}}}, {}, cache());
  CHECK(Ask(*other.client).text == "ok:A");
  CHECK(other.log->calls == 0);
  CHECK(other.client->Counters().cache_hits == 1);
  // Another prompt, template or option is another question.
  Ask(*s.client, "Solve level 2.");
  CHECK(s.log->calls == 2);
  Ask(*s.client, "Solve level 1.", false, "template-hash-2");
  CHECK(s.log->calls == 3);
  ClientOptions hotter;
  hotter.temperature = 1.0;
  Setup hot = Make({{0, {"ok:A", 0.9}}}, hotter, cache());
  Ask(*hot.client);
  CHECK(hot.log->calls == 1);
  // A cache that is off is never consulted.
  Setup off = Make({{0, {"ok:A", 0.9}}}, {}, ResponseCache(dir / "cache", CacheMode::kOff));
  Ask(*off.client);
  CHECK(off.log->calls == 1);
  CHECK(off.client->Counters().cache_hits == 0);
}

TEST_CASE("a second identical question answered by agreement is served by the cache",
          "[llm][client]") {
  // A provider without log-probabilities: three samples, all stored.
  TempDir dir;
  const auto cache = [&] { return ResponseCache(dir / "cache", CacheMode::kReadWrite); };
  Setup s = Make({{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:B"}}}, {}, cache());
  const Screened first = Ask(*s.client);
  REQUIRE(first.accepted);
  CHECK(s.log->calls == 3);
  // Another client on the folder finds all three samples.
  Setup other = Make({{0, {"ok:C"}}}, {}, cache());
  const Screened replayed = Ask(*other.client);
  CHECK(other.log->calls == 0);
  CHECK(other.client->Counters().cache_hits == 3);
  CHECK(replayed.text == "ok:A");
  // And so does the same client, asked the same question again.
  const Screened second = Ask(*s.client);
  CHECK(s.log->calls == 3);
  CHECK(s.client->Counters().cache_hits == 3);
  CHECK(second.text == first.text);
  CHECK(second.accepted);
}

TEST_CASE("a second run of several questions answered by agreement is served by the cache",
          "[llm][client]") {
  // What a second `mira prior build` does with a provider without log-probabilities: a fresh
  // client asks the same questions in the same order.
  TempDir dir;
  const auto cache = [&] { return ResponseCache(dir / "cache", CacheMode::kReadWrite); };
  const std::map<uint64_t, Scripted> script = {{0, {"ok:A"}}, {1, {"ok:A"}}, {2, {"ok:B"}}};
  Setup first = Make(script, {}, cache());
  for (const char* q : {"level 1", "level 2", "level 3"}) CHECK(Ask(*first.client, q).accepted);
  CHECK(first.log->calls == 9);
  Setup second = Make(script, {}, cache());
  for (const char* q : {"level 1", "level 2", "level 3"}) CHECK(Ask(*second.client, q).accepted);
  CHECK(second.log->calls == 0);
  CHECK(second.client->Counters().cache_hits == 9);
}

TEST_CASE("the replay provider answers from the cache only", "[llm][client]") {
  TempDir dir;
  const auto cache = [&] { return ResponseCache(dir / "cache", CacheMode::kReadWrite); };
  SECTION("an empty cache screens the question out") {
    ClientOptions o;
    Setup s = Make({{0, {"ok:A", 0.9}}}, o, cache(), "replay");
    const Screened r = Ask(*s.client);
    CHECK_FALSE(r.accepted);
    CHECK_THAT(r.reason, Catch::Contains("not in the cache"));
    CHECK(s.log->calls == 0);
    CHECK(s.client->Counters().screened_out == 1);
    CHECK(s.client->Counters().errors == 0);  // a miss is no provider failure
  }
  SECTION("a miss stops the run when misses are errors") {
    ClientOptions o;
    o.miss_is_error = true;
    Setup s = Make({{0, {"ok:A", 0.9}}}, o, cache(), "replay");
    CHECK_THROWS_AS(s.client->Ask("Solve level 1.", kHash, false, OkCanonical), core::RuntimeError);
    CHECK_THROWS_WITH(s.client->Ask("Solve level 1.", kHash, false, OkCanonical),
                      Catch::Contains("on_miss"));
    CHECK(s.log->calls == 0);
  }
  SECTION("a filled cache answers everything") {
    Setup fill = Make({{0, {"ok:A", 0.9}}}, {}, cache());
    Ask(*fill.client);
    ClientOptions o;
    o.miss_is_error = true;
    Setup s = Make({{0, {"ok:Z", 0.9}}}, o, cache(), "replay");
    const Screened r = Ask(*s.client);
    CHECK(r.accepted);
    CHECK(r.text == "ok:A");
    CHECK(s.log->calls == 0);
    CHECK(s.client->Counters().cache_hits == 1);
  }
}

TEST_CASE("every request writes one JSON line to the call log", "[llm][client]") {
  TempDir dir;
  Scripted fail;
  fail.fail = true;
  Setup s = Make({{0, {"ok:A", 0.9}}});
  s.client->SetCallLog(dir / "calls.jsonl");
  Ask(*s.client, "accepted");
  Setup low = Make({{0, {"ok:B", 0.1}}});
  low.client->SetCallLog(dir / "calls.jsonl");
  Ask(*low.client, "screened");
  Ask(*s.client, "online one", true);
  Setup broken = Make({{0, fail}});
  broken.client->SetCallLog(dir / "calls.jsonl");
  Ask(*broken.client, "fails");
  Setup silent = Make({{0, {"ok:A", 0.9}}});
  Ask(*silent.client, "not logged");

  const std::vector<std::string> lines = Lines(ReadText(dir / "calls.jsonl"));
  REQUIRE(lines.size() == 4);
  std::vector<json> docs;
  for (const std::string& line : lines) {
    INFO(line);
    REQUIRE(json::accept(line));
    docs.push_back(json::parse(line));
    CHECK(docs.back()["template"] == kHash);
  }
  CHECK(docs[0]["kind"] == "offline");
  CHECK(docs[0]["result"] == "accepted");
  CHECK(docs[0]["answer"] == "ok:A");
  CHECK(docs[0]["confidence"].get<double>() == Approx(0.9));
  CHECK(docs[1]["result"] == "screened_out");
  CHECK_THAT(docs[1]["reason"].get<std::string>(), Catch::Contains("below tau"));
  CHECK(docs[2]["kind"] == "online");
  CHECK(docs[2]["result"] == "accepted");
  CHECK(docs[3]["result"] == "error");
  CHECK_THAT(docs[3]["reason"].get<std::string>(), Catch::Contains("HTTP 503"));
}

TEST_CASE("a call log in a folder that does not exist is skipped without an error",
          "[llm][client]") {
  TempDir dir;
  Setup s = Make({{0, {"ok:A", 0.9}}});
  s.client->SetCallLog(dir / "missing" / "calls.jsonl");
  CHECK(Ask(*s.client).accepted);
  CHECK_FALSE(fs::exists(dir / "missing"));
}

}  // namespace
}  // namespace mira::llm
