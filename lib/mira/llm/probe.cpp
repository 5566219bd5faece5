#include "mira/llm/probe.h"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

namespace mira::llm {
namespace {

ChatRequest Question(const ClientOptions& s, const std::string& text, int max_tokens) {
  ChatRequest r;
  r.model = s.model;
  r.messages.push_back({"user", text});
  r.temperature = s.temperature;
  r.max_tokens = max_tokens;
  r.logprobs = s.logprobs != LogprobsMode::kOff;
  return r;
}

std::string Shorten(std::string text, size_t max = 40) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  if (text.size() > max) text = text.substr(0, max) + "...";
  return text;
}

}  // namespace

bool ProbeReport::Servable() const {
  return std::all_of(rows.begin(), rows.end(), [](const ProbeRow& r) { return r.ok; });
}

ProbeReport ProbeServer(OpenAiOptions options, const ClientOptions& s) {
  ProbeReport report;
  options.max_retries = std::min(options.max_retries, 1);
  OpenAiProvider provider(options);
  ProviderError error;

  // 1. One word: reachable, the model, the token-limit field, temperature, log-probs.
  ChatRequest first = Question(s, "Answer with one word: yes.", 16);
  first.seed = RunSampleSeed(options.run_seed, 0);
  const std::optional<ChatResponse> hello = provider.Complete(first, &error);
  if (!hello) {
    report.rows.push_back({"reachable", "no: " + error.message, false, ""});
    return report;
  }
  const Choice& c = hello->choices.front();
  report.rows.push_back(
      {"reachable",
       fmt::format("yes, answered \"{}\" in {:.0f} ms", Shorten(c.text), hello->latency_ms), true,
       ""});
  {
    ProbeRow row{"model", "", true, ""};
    if (hello->served_model.empty()) {
      row.result = fmt::format("asked '{}', the answer names none", s.model);
    } else if (hello->served_model == s.model) {
      row.result = fmt::format("'{}'", s.model);
    } else {
      // Servers name snapshots ("gpt-4o" -> "gpt-4o-2024-08-06") or ignore the field (llama.cpp
      // serves the model it loaded): not wrong, but worth seeing.
      row.result = fmt::format("asked '{}', served '{}'", s.model, hello->served_model);
      row.warning = "the server answered with another model name than llm.model";
    }
    report.rows.push_back(row);
  }
  {
    const TokenLimitField field = provider.TokenField();
    ProbeRow row{"token limit", TokenLimitFieldName(field), true, ""};
    if (options.token_limit_field == TokenLimitField::kAuto &&
        field != TokenLimitField::kMaxTokens) {
      row.result += " (it refuses max_tokens; llm.token_limit_field auto switches)";
    }
    report.rows.push_back(row);
  }
  {
    ProbeRow row{"temperature", fmt::format("{} accepted", s.temperature), true, ""};
    if (provider.TemperatureRefused()) {
      row.result = fmt::format("{} refused: answers come at the server's default", s.temperature);
      row.warning = "the model refuses llm.temperature; set it to what the model takes (often 1)";
    }
    report.rows.push_back(row);
  }
  const bool logprobs = !c.logprobs.empty();
  {
    ProbeRow row{"log-probs", "", true, ""};
    if (s.logprobs == LogprobsMode::kOff) {
      row.result = "not asked (llm.logprobs off)";
    } else if (logprobs) {
      row.result = fmt::format("yes, one per token ({} tokens)", c.logprobs.size());
    } else {
      row.result =
          provider.LogprobsRefused() ? "refused by the model (HTTP 400/403)" : "none in the answer";
      if (s.logprobs == LogprobsMode::kOn) {
        row.ok = false;
        row.result += ", but llm.logprobs is on: use auto (agreement screening) or another server";
      }
    }
    report.rows.push_back(row);
  }

  // 2. n = 2: informative only, since mira asks one completion per request.
  {
    provider.SetSendN(true);
    ChatRequest two = first;
    two.n = 2;
    ProviderError e;
    const std::optional<ChatResponse> r = provider.Complete(two, &e);
    provider.SetSendN(false);
    ProbeRow row{"n", "", true, ""};
    if (!r) {
      row.result = "n = 2 refused (" + Shorten(e.message, 60) + ")";
    } else if (r->choices.size() == 2) {
      row.result = "n = 2 gives 2 choices";
    } else {
      row.result = fmt::format("n = 2 gives {} choice(s): ignored", r->choices.size());
    }
    row.result += "; mira asks one completion per request, so any server does";
    report.rows.push_back(row);
  }

  // 3. seed: the same seed twice and another, at the configured temperature.
  bool samples_vary = true;
  double tokens_per_s = -1.0;
  {
    ProbeRow row{"seed", "", true, ""};
    ChatRequest digits = Question(s, "Write eight random digits and nothing else.", 24);
    digits.logprobs = false;
    std::vector<std::string> texts;
    for (const int sample : {0, 0, 1}) {
      digits.seed = RunSampleSeed(options.run_seed, sample);
      ProviderError e;
      const std::optional<ChatResponse> r = provider.Complete(digits, &e);
      if (!r) {
        row.result = "not measured (" + Shorten(e.message, 60) + ")";
        break;
      }
      texts.push_back(r->choices.front().text);
      if (r->completion_tokens > 0 && r->latency_ms > 0) {
        tokens_per_s = std::max(tokens_per_s, r->completion_tokens / (r->latency_ms / 1000.0));
      }
    }
    if (texts.size() == 3) {
      const bool same_seed_same = texts[0] == texts[1];
      const bool other_seed_differs = texts[0] != texts[2];
      samples_vary = texts[0] != texts[1] || texts[0] != texts[2];
      if (same_seed_same && other_seed_differs) {
        row.result = "honoured: the same seed gave the same answer, another seed another";
      } else if (same_seed_same) {
        row.result = "the same answer for every seed (a deterministic server or temperature 0)";
      } else {
        row.result =
            "not honoured: the same seed gave different answers (a rerun asks anew; "
            "the cache keeps the first answers)";
      }
    }
    report.rows.push_back(row);
  }
  report.rows.push_back(
      {"speed",
       tokens_per_s > 0
           ? fmt::format("{:.0f} ms for a one-word answer, ~{:.0f} tokens/s", hello->latency_ms,
                         tokens_per_s)
           : fmt::format("{:.0f} ms for a one-word answer (no token counts)", hello->latency_ms),
       true, ""});

  // 4. The screening a run would use with this server.
  {
    ProbeRow row{"screening", "", true, ""};
    if (!s.screening) {
      row.result = "off (llm.screening false): every parsable answer is used";
    } else if (logprobs && s.logprobs != LogprobsMode::kOff) {
      row.result = fmt::format(
          "token probability: one sample, accepted at a geometric mean >= llm.tau {}{}", s.tau,
          s.confidence_unit == ConfidenceUnit::kValue ? " for every quoted value of the answer"
                                                      : "");
    } else {
      row.result = fmt::format(
          "{}-sample agreement (no log-probs): accepted when >= llm.agreement {:.2f} agree",
          s.samples, s.agreement);
      if (s.temperature <= 0.0 || !samples_vary) {
        row.warning =
            "agreement over identical samples passes a wrong answer as readily as a right one: "
            "set llm.temperature above 0, or use a server with log-probs";
      } else if (s.samples < 2) {
        row.warning = "llm.samples 1: agreement of one sample accepts every parsable answer";
      }
    }
    report.rows.push_back(row);
  }
  return report;
}

std::string FormatProbe(const ProbeReport& report, const std::string& base_url) {
  std::string out =
      fmt::format("LLM server at {}:\n\n| capability | result |\n| --- | --- |\n", base_url);
  for (const ProbeRow& r : report.rows) {
    out += fmt::format("| {} | {}{} |\n", r.capability, r.ok ? "" : "FAILS: ", r.result);
  }
  out += "\n";
  for (const ProbeRow& r : report.rows) {
    if (!r.warning.empty()) out += fmt::format("warning ({}): {}\n", r.capability, r.warning);
  }
  out += report.Servable() ? "This server can serve the config as set.\n"
                           : "This server cannot serve the config as set (rows marked FAILS).\n";
  return out;
}

}  // namespace mira::llm
