# libFuzzer targets, built only with clang (tests/CMakeLists.txt): the `fuzz` preset (clang, the
# libraries instrumented with -fsanitize=fuzzer-no-link,address,undefined), `make fuzz` builds
# and runs them (tests/fuzz/run.sh). clang 14 with libstdc++ 12 has no asio::awaitable, so the
# targets do not link lvmagp_actor: they build the coroutine-free part of it (parser, JSON,
# messages, envelopes, codec) over lvmagp_core; fuzz_fits links lvmagp_image.
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  set(actor_src ${PROJECT_SOURCE_DIR}/src/actor)
  add_library(lvmagp_actor_fuzzable STATIC
    ${actor_src}/parser.cpp ${actor_src}/json.cpp ${actor_src}/codec.cpp
    ${actor_src}/message.cpp ${actor_src}/envelope.cpp)
  target_include_directories(lvmagp_actor_fuzzable PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(lvmagp_actor_fuzzable PUBLIC lvmagp::core RapidJSON nlohmann_json::nlohmann_json)
  target_compile_options(lvmagp_actor_fuzzable PRIVATE ${LVMAGP_WARNINGS})
  foreach(target fuzz_parser fuzz_json fuzz_fits)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE lvmagp_actor_fuzzable lvmagp::image)
    target_compile_options(${target} PRIVATE ${LVMAGP_WARNINGS} -fsanitize=fuzzer,address,undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
