# The one lvmagp binary: apps/lvmagp/main.cpp plus one commands_<name>.cpp per subcommand (and
# the files they share), built as a library (lvmagp_app) so tests can drive the subcommands
# in-process.
file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lvmagp/*.cpp)
list(REMOVE_ITEM app_sources ${CMAKE_CURRENT_SOURCE_DIR}/lvmagp/main.cpp)
add_library(lvmagp_app STATIC ${app_sources})
target_include_directories(lvmagp_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lvmagp_app PUBLIC lvmagp::web lvmagp::view lvmagp::agp lvmagp::sim_devices lvmagp::instruments lvmagp::devices_aravis lvmagp::devices_indi lvmagp::devices lvmagp::actor lvmagp::sim lvmagp::astrometry lvmagp::image lvmagp::core
  CLI11::CLI11 nlohmann_json::nlohmann_json)
lvmagp_target_defaults(lvmagp_app)
if(LVMAGP_SANITIZE)
  target_link_options(lvmagp_app INTERFACE ${LVMAGP_SANITIZERS})
endif()
add_executable(lvmagp lvmagp/main.cpp)
target_link_libraries(lvmagp PRIVATE lvmagp_app)
lvmagp_target_defaults(lvmagp)
