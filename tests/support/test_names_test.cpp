// ctest runs each Catch2 test by name through CMake lists, where ';' splits a name and '[' or ']'
// merges the names that follow into one: such a name would silently drop tests from ctest.
#include <catch2/catch.hpp>

TEST_CASE("test names avoid the characters ctest cannot carry", "[meta]") {
  const auto& tests = Catch::getRegistryHub().getTestCaseRegistry().getAllTests();
  REQUIRE(tests.size() > 50);
  for (const auto& t : tests) {
    INFO(t.name);
    CHECK(t.name.find_first_of(";[]") == std::string::npos);
    CHECK(t.name.rfind("-", 0) != 0);  // a leading '-' reads as a Catch2 option
  }
}
