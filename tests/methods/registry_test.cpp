// Every method of the table has a maker, and nothing else does.
#include "mira/methods/registry.h"

#include <catch2/catch.hpp>

#include "mira/experiment/methods.h"

namespace mira::methods {
namespace {

TEST_CASE("every method of the table has a maker", "[methods][registry]") {
  for (const experiment::MethodInfo& m : experiment::Methods()) {
    INFO(m.name);
    CHECK(HasMaker(m.name));
  }
  CHECK_FALSE(HasMaker("nope"));
}

}  // namespace
}  // namespace mira::methods
