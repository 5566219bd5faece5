// meta.json's level sets: a range recorded as its spec, a list as its seeds, and both read back
// (runs before ranges were recorded as such listed every seed).
#include "mira/run/train.h"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "mira/core/error.h"

using mira::core::LevelSet;
using mira::run::LevelSeedsFromJson;
using mira::run::LevelSetJson;
using nlohmann::json;

TEST_CASE("meta.json records a level range as count and start, a list as its seeds",
          "[run][meta]") {
  std::vector<uint64_t> million(1000000);
  for (size_t i = 0; i < million.size(); ++i) million[i] = 1000000 + i;
  const json range = LevelSetJson(LevelSet{million, true});
  CHECK(range == json({{"count", 1000000}, {"start", 1000000}}));
  CHECK(LevelSeedsFromJson(range) == million);
  const json list = LevelSetJson(LevelSet{{7, 3, 11}, false});
  CHECK(list == json({7, 3, 11}));
  CHECK(LevelSeedsFromJson(list) == std::vector<uint64_t>{7, 3, 11});
}

TEST_CASE("meta.json level sets of older runs (lists) and damaged ones", "[run][meta]") {
  std::vector<uint64_t> listed(64);
  for (size_t i = 0; i < listed.size(); ++i) listed[i] = i;
  CHECK(LevelSeedsFromJson(json(listed)) == listed);
  for (const char* bad : {R"({"count": 3})", R"({"count": -1, "start": 0})", R"([1, "2"])",
                          R"({"count": 2, "start": 18446744073709551615})", R"("0-9")",
                          R"({"count": 1000000000000, "start": 0})"}) {
    INFO(bad);
    CHECK_THROWS_AS(LevelSeedsFromJson(json::parse(bad)), mira::core::RuntimeError);
  }
  // The last seed may be the largest there is.
  CHECK(LevelSeedsFromJson(json::parse(R"({"count": 1, "start": 18446744073709551615})")) ==
        std::vector<uint64_t>{18446744073709551615ull});
}
