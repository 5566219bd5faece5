find_package(Catch2 2 REQUIRED)
include(Catch)

# Catch2's main in its own object library, compiled once.
add_library(mira_catch_main OBJECT catch_main.cpp)
target_link_libraries(mira_catch_main PUBLIC Catch2::Catch2)

file(GLOB_RECURSE MIRA_TEST_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/env/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/nn/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/rl/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/memory/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/shaping/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/llm/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/methods/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/skills/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/experiment/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/run/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/report/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/conformance/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/e2e/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
# The executable's own pieces with unit tests (the rest is tested through the binary).
set(MIRA_APP_SOURCES_TESTED ${CMAKE_SOURCE_DIR}/apps/mira/progress.cpp)
add_executable(mira_tests ${MIRA_TEST_SOURCES} ${MIRA_APP_SOURCES_TESTED}
               $<TARGET_OBJECTS:mira_catch_main>)
target_include_directories(mira_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                           ${CMAKE_SOURCE_DIR}/apps/mira)
# The heavy headers nearly every test includes, parsed once instead of once per file.
target_precompile_headers(mira_tests PRIVATE <catch2/catch.hpp> <nlohmann/json.hpp>
                          <fmt/format.h> <filesystem> <map> <string> <vector>)
target_link_libraries(mira_tests PRIVATE mira_lib Catch2::Catch2)
# The tests' own code is assertions and set-up around the library's, which keeps the build's
# optimisation. At -Og it compiles in 60% of the time of -O3 (gcc); under the sanitizers, at -O0
# in a third of the time of -O1 (clang), for 10% more test time (JSON parsed in tests runs
# slower).
set(MIRA_TEST_OPT "" CACHE STRING
    "Optimisation flag for the test code (default: -Og, and -O0 with MIRA_SANITIZE)")
set(test_opt "${MIRA_TEST_OPT}")
if(test_opt STREQUAL "")
  set(test_opt $<IF:$<BOOL:${MIRA_SANITIZE}>,-O0,-Og>)
endif()
target_compile_options(mira_tests PRIVATE ${test_opt})
target_compile_definitions(mira_tests PRIVATE
  MIRA_BINARY="$<TARGET_FILE:mira>"
  MIRA_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  MIRA_GOLDEN_DIR="${CMAKE_SOURCE_DIR}/tests/data/golden/minigrid")
# The end-to-end tests run the real binary.
add_dependencies(mira_tests mira)

catch_discover_tests(mira_tests
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
  PROPERTIES ENVIRONMENT "NO_COLOR=1")

# Fuzz targets for the parsers of outside input, and their tests.
add_subdirectory(fuzz)

# Sweeps on GNU parallel and on a single-node Slurm cluster started for the test (shell
# scripts; scripts/test installs parallel, slurmctld, slurmd, slurm-client and munge).
add_test(NAME sweep_local_parallel
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/sweep_local_test.sh $<TARGET_FILE:mira>
                 ${CMAKE_SOURCE_DIR})
add_test(NAME slurm_array_sweep
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_test.sh $<TARGET_FILE:mira>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(sweep_local_parallel slurm_array_sweep PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

# scripts/plot groups as mira report does, checked on its --spec output (needs no matplotlib).
add_test(NAME plot_script
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/plot_test.sh $<TARGET_FILE:mira>
                 ${CMAKE_SOURCE_DIR})

# A run's TensorBoard event files decoded with Debian's protobuf library (python3-protobuf), not
# with mira's own code.
add_test(NAME tensorboard_events
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/tensorboard_test.py
                 $<TARGET_FILE:mira> ${CMAKE_SOURCE_DIR})
