cmake_minimum_required(VERSION 3.25)
project(mira VERSION 0.1.0 DESCRIPTION "Memory-Integrated RL Agent" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(MIRA_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MIRA_WERROR "Treat warnings in mira's own code as errors" OFF)
option(MIRA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MIRA_FUZZ "Instrument for libFuzzer (clang, with MIRA_SANITIZE) and fuzz in the tests" OFF)
option(MIRA_UNITY "Compile sources in unity batches: full builds in about half the time, edits recompiling a whole batch (OFF while editing)" ON)
option(MIRA_NATIVE "Optimise for the build machine's CPU (-march=native); off for portable binaries" ON)

# Every dependency comes from Debian 12; nothing is fetched at build time.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CURL REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)

# Flags for mira's own targets only (dependencies keep theirs).
add_library(mira_flags INTERFACE)
target_compile_options(mira_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
# No silent fused multiply-adds: MiniGrid's reward 1 - 0.9 * (t / max_steps) must round exactly as
# in Python, and scalar results must not depend on -march. (Eigen's kernels use FMA explicitly.)
target_compile_options(mira_flags INTERFACE -ffp-contract=off)
if(MIRA_WERROR)
  target_compile_options(mira_flags INTERFACE -Werror)
endif()
if(MIRA_SANITIZE)
  target_compile_options(mira_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                              -fno-sanitize-recover=undefined)
  target_link_options(mira_flags INTERFACE -fsanitize=address,undefined)
endif()
if(MIRA_FUZZ)
  # Coverage for libFuzzer in every target; only the fuzz targets (tests/fuzz) link its main.
  # The sanitizer runtime provides the coverage hooks the other executables need.
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT MIRA_SANITIZE)
    message(FATAL_ERROR "MIRA_FUZZ needs clang++ (-DCMAKE_CXX_COMPILER=clang++) and MIRA_SANITIZE")
  endif()
  target_compile_options(mira_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(MIRA_NATIVE)
  target_compile_options(mira_flags INTERFACE -march=native)
endif()

# Version, git sha and dirty flag, regenerated at every build (the file only changes when they do).
add_custom_target(mira_version ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/mira/version_info.h
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/mira/version_info.h
  COMMENT "Stamping version")

add_subdirectory(lib)
add_subdirectory(apps/mira)
if(MIRA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
