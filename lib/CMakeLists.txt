# One static library from every source under lib/mira (namespace mira::<layer>).
file(GLOB_RECURSE MIRA_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mira/*.cpp)
add_library(mira_lib STATIC ${MIRA_LIB_SOURCES})
add_dependencies(mira_lib mira_version)
target_include_directories(mira_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                           ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(mira_lib
  PUBLIC mira_flags Eigen3::Eigen yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
         Threads::Threads
  PRIVATE CURL::libcurl OpenSSL::Crypto)
