# libFuzzer targets; built only with clang (the lead adds `add_subdirectory(fuzz)` to
# tests/CMakeLists.txt). Run: build/<dir>/tests/fuzz/fuzz_parser -max_total_time=60
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  foreach(target fuzz_parser fuzz_json)
    add_executable(${target} ${target}.cpp)
    target_link_libraries(${target} PRIVATE lvmagp_actor)
    target_compile_options(${target} PRIVATE ${LVMAGP_WARNINGS} -fsanitize=fuzzer,address,undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()
