# Fuzz targets for every parser of outside input (what each covers: the head of its source).
# With MIRA_FUZZ (clang): each target links libFuzzer, and fuzz_run_<name> runs its corpus and
# regression inputs, then fuzzes briefly from a copy of the corpus (run_fuzz.sh).
# Without: each target links replay_main.cpp, and fuzz_replay_<name> runs the same inputs once.
set(MIRA_FUZZ_TARGETS answer cache checkpoint config golden graph_file openai)
set(MIRA_FUZZ_SECONDS 8 CACHE STRING "Seconds each fuzz_run_<name> test fuzzes for")

if(NOT MIRA_FUZZ)
  add_library(mira_fuzz_replay_main OBJECT replay_main.cpp)
  target_link_libraries(mira_fuzz_replay_main PRIVATE mira_flags)
endif()

foreach(name ${MIRA_FUZZ_TARGETS})
  set(target fuzz_${name})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  if(MIRA_FUZZ)
    add_executable(${target} ${name}_fuzz.cpp)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${target} ${name}_fuzz.cpp $<TARGET_OBJECTS:mira_fuzz_replay_main>)
  endif()
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_link_libraries(${target} PRIVATE mira_lib)

  if(MIRA_FUZZ)
    # libFuzzer first runs every corpus and regression input once, then fuzzes.
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/json.dict)
    if(name STREQUAL "config")
      set(dict ${CMAKE_CURRENT_SOURCE_DIR}/yaml.dict)
    elseif(name STREQUAL "checkpoint")
      set(dict "")
    endif()
    add_test(NAME fuzz_run_${name}
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh $<TARGET_FILE:${target}>
                     ${corpus} ${regressions} ${MIRA_FUZZ_SECONDS} ${dict})
    set_tests_properties(fuzz_run_${name} PROPERTIES LABELS fuzz PROCESSORS 1 TIMEOUT 120)
  else()
    add_test(NAME fuzz_replay_${name} COMMAND ${target} --require ${corpus} ${regressions})
    set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS fuzz PROCESSORS 1 TIMEOUT 120)
  endif()
endforeach()
