// The nesting guard in front of every parser of outside JSON.
#include "mira/core/json_depth.h"

#include <catch2/catch.hpp>
#include <string>

#include "mira/core/error.h"
#include "mira/llm/cache.h"
#include "mira/memory/graph_file.h"

using mira::core::JsonNestingDepth;

TEST_CASE("JsonNestingDepth counts brackets and braces outside strings", "[core][json]") {
  CHECK(JsonNestingDepth("42") == 0);
  CHECK(JsonNestingDepth(R"({"a": [1, {"b": []}]})") == 4);
  CHECK(JsonNestingDepth(R"({"a": "[[[[{{{{"})") == 1);
  CHECK(JsonNestingDepth(R"(["\"[[[", [1]])") == 2);
  CHECK(JsonNestingDepth(std::string(100000, '[')) == 100000);
}

TEST_CASE("deeply nested graph files and cache entries are refused, not parsed", "[core][json]") {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string graph =
      R"({"format": "mira-graph", "version": 1, "env": "doorkey", "x": )" + deep + "}";
  CHECK_THROWS_AS(mira::memory::ParseGraph(graph, "deep.json"), mira::core::RuntimeError);
  std::string why;
  CHECK_FALSE(
      mira::llm::ParseCacheEntry(R"({"format": "mira-llm-cache-v1", "x": )" + deep + "}", &why));
  CHECK(why.find("deeply") != std::string::npos);
}
