file(GLOB MIRA_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(mira ${MIRA_APP_SOURCES})
target_link_libraries(mira PRIVATE mira_lib CLI11::CLI11)
