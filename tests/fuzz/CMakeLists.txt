# libFuzzer targets, built only with clang (tests/CMakeLists.txt). clang 14 with libstdc++ 12 has
# no asio::awaitable, so the targets do not link lvmagp_actor: they build the coroutine-free part
# of it (parser, JSON, messages, envelopes, codec) over lvmagp_core. For coverage-guided fuzzing
# the libraries need instrumenting too: configure with
#   CXX=clang++ cmake ... -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address,undefined
# Run: build/<dir>/tests/fuzz/fuzz_parser -max_total_time=30 (fuzz_json likewise).
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  set(actor_src ${PROJECT_SOURCE_DIR}/src/actor)
  add_library(lvmagp_actor_fuzzable STATIC
    ${actor_src}/parser.cpp ${actor_src}/json.cpp ${actor_src}/codec.cpp
    ${actor_src}/message.cpp ${actor_src}/envelope.cpp)
  target_include_directories(lvmagp_actor_fuzzable PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(lvmagp_actor_fuzzable PUBLIC lvmagp::core RapidJSON nlohmann_json::nlohmann_json)
  target_compile_options(lvmagp_actor_fuzzable PRIVATE ${LVMAGP_WARNINGS})
  foreach(target fuzz_parser fuzz_json)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE lvmagp_actor_fuzzable)
    target_compile_options(${target} PRIVATE ${LVMAGP_WARNINGS} -fsanitize=fuzzer,address,undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
