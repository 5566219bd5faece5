// The oracle prior's size estimate against the prior it estimates.
#include "mira/memory/oracle.h"

#include <catch2/catch.hpp>

using mira::env::EnvParams;
using mira::memory::EstimateOracleSegments;
using mira::memory::OracleOptions;
using mira::memory::OraclePrior;

TEST_CASE("the oracle estimate is the prior's size on the levels it samples, scaled to all",
          "[memory][oracle]") {
  for (const char* name : {"doorkey", "redbluedoors", "lavacrossing"}) {
    INFO(name);
    EnvParams p;
    p.name = name;
    std::vector<uint64_t> levels(12);
    for (size_t i = 0; i < levels.size(); ++i) levels[i] = 40 + 3 * i;
    for (int stage : {0, 1, 2}) {
      INFO("from stage " << stage);
      OracleOptions o;
      o.from_stage = stage;
      const double built = static_cast<double>(OraclePrior(p, levels, o).Segments().size());
      // Sampling every level gives the exact count; sampling the first 4 scales their count.
      CHECK(EstimateOracleSegments(p, levels, o, levels.size()) == built);
      const std::vector<uint64_t> first(levels.begin(), levels.begin() + 4);
      const double first_built = static_cast<double>(OraclePrior(p, first, o).Segments().size());
      CHECK(EstimateOracleSegments(p, levels, o, 4) == Approx(first_built * 3.0));
    }
  }
  EnvParams p;
  p.name = "doorkey";
  CHECK(EstimateOracleSegments(p, {}, OracleOptions{}) == 0.0);
}
