# One static library from every source under lib/mira (namespace mira::<layer>).
file(GLOB_RECURSE MIRA_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mira/*.cpp)
add_library(mira_lib STATIC ${MIRA_LIB_SOURCES})
add_dependencies(mira_lib mira_version)
if(MIRA_UNITY)
  # Eight sources (in path order, so mostly one layer's) compiled as one unit share the
  # instantiations of Eigen, fmt, JSON and spdlog: about half the compiler's time.
  set_target_properties(mira_lib PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
endif()
target_include_directories(mira_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                           ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(mira_lib
  PUBLIC mira_flags Eigen3::Eigen yaml-cpp spdlog::spdlog nlohmann_json::nlohmann_json
         Threads::Threads
  PRIVATE CURL::libcurl OpenSSL::Crypto)

# The prompt templates in prompts/ are compiled in (llm/prompts.h), so the binary needs no data
# files; a config may still point at another template file. Editing a template re-runs cmake.
file(GLOB MIRA_PROMPTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/prompts/*.txt)
list(SORT MIRA_PROMPTS)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MIRA_PROMPTS})
set(MIRA_PROMPTS_CPP "// Generated from prompts/*.txt by lib/CMakeLists.txt.\n")
string(APPEND MIRA_PROMPTS_CPP "#include \"mira/llm/prompts.h\"\nnamespace mira::llm {\n")
string(APPEND MIRA_PROMPTS_CPP "const std::vector<EmbeddedPrompt>& EmbeddedPrompts() {\n")
string(APPEND MIRA_PROMPTS_CPP "  static const std::vector<EmbeddedPrompt> prompts = {\n")
foreach(file ${MIRA_PROMPTS})
  get_filename_component(name ${file} NAME)
  file(READ ${file} text)
  string(APPEND MIRA_PROMPTS_CPP "    {\"${name}\", R\"mira_prompt(${text})mira_prompt\"},\n")
endforeach()
string(APPEND MIRA_PROMPTS_CPP "  };\n  return prompts;\n}\n}  // namespace mira::llm\n")
set(MIRA_PROMPTS_OUT ${CMAKE_BINARY_DIR}/generated/prompts_embedded.cpp)
if(EXISTS ${MIRA_PROMPTS_OUT})
  file(READ ${MIRA_PROMPTS_OUT} MIRA_PROMPTS_OLD)
else()
  set(MIRA_PROMPTS_OLD "")
endif()
if(NOT "${MIRA_PROMPTS_OLD}" STREQUAL "${MIRA_PROMPTS_CPP}")
  file(WRITE ${MIRA_PROMPTS_OUT} "${MIRA_PROMPTS_CPP}")
endif()
target_sources(mira_lib PRIVATE ${MIRA_PROMPTS_OUT})
