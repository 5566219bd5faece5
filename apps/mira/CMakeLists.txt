file(GLOB MIRA_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mira ${MIRA_APP_SOURCES})
target_link_libraries(mira PRIVATE mira_lib CLI11::CLI11)
# Every command file instantiates the same CLI11, fmt and JSON code: compiled as one unit they
# take a quarter of the compiler's time (clang with sanitizers: 42 s instead of 170 s).
if(MIRA_UNITY)
  set_target_properties(mira PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
endif()
