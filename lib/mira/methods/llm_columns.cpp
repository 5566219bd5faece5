#include "mira/methods/llm_columns.h"

#include <array>

namespace mira::methods {

const std::vector<std::string>& LlmColumns() {
  static const std::vector<std::string> columns = {
      "llm/queries_offline", "llm/queries_online", "llm/completions", "llm/cache_hits",
      "llm/screened_out",    "llm/errors",         "llm/tokens_in",   "llm/tokens_out"};
  return columns;
}

namespace {

// The counters in LlmColumns() order (also their checkpoint order); C may be const.
template <typename C>
auto Fields(C& c) {
  return std::array{&c.queries_offline, &c.queries_online, &c.completions, &c.cache_hits,
                    &c.screened_out,    &c.errors,         &c.tokens_in,   &c.tokens_out};
}

}  // namespace

void AppendLlmColumns(const llm::ClientCounters& c, std::vector<double>& extra) {
  for (const int64_t* v : Fields(c)) extra.push_back(static_cast<double>(*v));
}

void AddCounters(llm::ClientCounters& to, const llm::ClientCounters& from) {
  const auto src = Fields(from);
  const auto dst = Fields(to);
  for (size_t i = 0; i < dst.size(); ++i) *dst[i] += *src[i];
}

void SaveCounters(const llm::ClientCounters& c, core::BlobWriter& w) {
  for (const int64_t* v : Fields(c)) w.U64(static_cast<uint64_t>(*v));
}

llm::ClientCounters LoadCounters(core::BlobReader& in) {
  llm::ClientCounters c;
  for (int64_t* v : Fields(c)) *v = static_cast<int64_t>(in.U64());
  return c;
}

}  // namespace mira::methods
