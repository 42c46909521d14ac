# RabbitMQ integration tests of the actor runtime (a private broker per run, python3-pika peers,
# the lvmagp send CLI): a binary of their own with CTest label "broker", so the fast suite
# (lvmagp_actor_tests, label "actor") stays fast. Enabled by add_subdirectory(actor) in
# tests/CMakeLists.txt; `ctest -L broker` runs them.
file(GLOB broker_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/broker/*_test.cpp)
get_filename_component(lvmagp_root ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
# `lvmagp send` is compiled in from its own source (it needs only the actor layer); the lvmagp
# binary is only run (by sim_broker_test.cpp), not linked.
add_executable(lvmagp_actor_broker_tests ${broker_sources}
  ${lvmagp_root}/apps/lvmagp/commands_send.cpp)
target_include_directories(lvmagp_actor_broker_tests PRIVATE ${lvmagp_root}/apps)
target_link_libraries(lvmagp_actor_broker_tests PRIVATE lvmagp_actor CLI11::CLI11 GTest::gtest
  GTest::gmock GTest::gtest_main)
target_compile_definitions(lvmagp_actor_broker_tests PRIVATE
  LVMAGP_SOURCE_DIR="${lvmagp_root}" LVMAGP_BINARY_DIR="${PROJECT_BINARY_DIR}")
lvmagp_target_defaults(lvmagp_actor_broker_tests)
# sim_broker_test.cpp runs the lvmagp binary itself (`lvmagp sim --amqp`, `lvmagp send`).
add_dependencies(lvmagp_actor_broker_tests lvmagp)
target_compile_definitions(lvmagp_actor_broker_tests PRIVATE LVMAGP_CLI="$<TARGET_FILE:lvmagp>")
# COST: the longest tests start first under `ctest -j` (a fresh clone has no timings), so they do
# not run alone at the end while the other slot is idle.
gtest_discover_tests(lvmagp_actor_broker_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS broker TIMEOUT 300 COST 100)
