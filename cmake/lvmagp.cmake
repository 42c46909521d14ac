# Helpers that keep every library, test and benchmark built the same way.

set(LVMAGP_WARNINGS -Wall -Wextra -Wpedantic -Werror)
set(LVMAGP_SANITIZERS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)

function(lvmagp_target_defaults target)
  target_compile_options(${target} PRIVATE ${LVMAGP_WARNINGS})
  if(LVMAGP_SANITIZE)
    # The sanitizer build is -O1 (CMakePresets.json; -O0 made its tests slow). There GCC 12 warns
    # inside the libraries it inlines: maybe-uninitialized in libstdc++'s <regex> (_State moves),
    # mismatched-new-delete in asio's awaitable frames (aligned_alloc matched by its own delete).
    # The dev build (-O2, no sanitizers) keeps both warnings.
    target_compile_options(${target} PRIVATE ${LVMAGP_SANITIZERS} -Wno-maybe-uninitialized
                                             -Wno-mismatched-new-delete)
    target_link_options(${target} PRIVATE ${LVMAGP_SANITIZERS})
  endif()
endfunction()

# lvmagp_library(<name> [DEPENDS <targets>...])
# Builds src/<name>/*.cpp into lvmagp_<name>; headers are included as "<name>/<file>.hpp".
function(lvmagp_library name)
  cmake_parse_arguments(ARG "" "" "DEPENDS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
  if(sources)
    add_library(lvmagp_${name} STATIC ${sources})
    target_include_directories(lvmagp_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(lvmagp_${name} PUBLIC ${ARG_DEPENDS})
    lvmagp_target_defaults(lvmagp_${name})
    if(LVMAGP_SANITIZE)
      target_link_options(lvmagp_${name} INTERFACE ${LVMAGP_SANITIZERS})
    endif()
  else()
    add_library(lvmagp_${name} INTERFACE)
    target_include_directories(lvmagp_${name} INTERFACE ${PROJECT_SOURCE_DIR}/src)
    target_link_libraries(lvmagp_${name} INTERFACE ${ARG_DEPENDS})
  endif()
  add_library(lvmagp::${name} ALIAS lvmagp_${name})
endfunction()

# lvmagp_tests(<name> [DEPENDS <targets>...] [PROPERTIES <ctest properties>...])
# Builds tests/<name>/*_test.cpp into one binary lvmagp_<name>_tests that links lvmagp_<name>
# (and so only the layers below it) and registers each test case with CTest (label <name>, plus
# PROPERTIES, e.g. a RESOURCE_LOCK).
function(lvmagp_tests name)
  cmake_parse_arguments(ARG "" "" "DEPENDS;PROPERTIES" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*_test.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(lvmagp_${name}_tests ${sources})
  if(TARGET lvmagp_${name})
    target_link_libraries(lvmagp_${name}_tests PRIVATE lvmagp_${name})
  endif()
  target_link_libraries(lvmagp_${name}_tests PRIVATE ${ARG_DEPENDS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(lvmagp_${name}_tests PRIVATE
    LVMAGP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" LVMAGP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  lvmagp_target_defaults(lvmagp_${name}_tests)
  gtest_discover_tests(lvmagp_${name}_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${name} ${ARG_PROPERTIES})
endfunction()

# lvmagp_bench(<name> [DEPENDS <targets>...]): bench/<name>_bench.cpp, never registered with CTest.
# LVMAGP_SOURCE_DIR is the absolute source root, for every file a benchmark opens there: a
# benchmark runs from any directory (`make bench` from the root, by hand from build/dev/bench).
function(lvmagp_bench name)
  cmake_parse_arguments(ARG "" "" "DEPENDS" ${ARGN})
  add_executable(${name}_bench ${CMAKE_CURRENT_SOURCE_DIR}/${name}_bench.cpp)
  target_link_libraries(${name}_bench PRIVATE ${ARG_DEPENDS} benchmark::benchmark)
  target_compile_definitions(${name}_bench PRIVATE LVMAGP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  lvmagp_target_defaults(${name}_bench)
endfunction()

# lvmagp_link_closure(<target> <out_var>): every target that <target> links, directly or through
# others (INTERFACE_LINK_LIBRARIES, $<LINK_ONLY:...> included), by its real name (aliases
# resolved), <target> itself left out. Entries that are not targets (flags, plain library names,
# other generator expressions) are skipped.
function(lvmagp_link_closure target out_var)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo item)
    if(item MATCHES "^\\$<LINK_ONLY:(.+)>$")
      set(item "${CMAKE_MATCH_1}")
    endif()
    if(NOT TARGET "${item}")
      continue()
    endif()
    get_target_property(aliased "${item}" ALIASED_TARGET)
    if(aliased)
      set(item "${aliased}")
    endif()
    if(item IN_LIST seen)
      continue()
    endif()
    list(APPEND seen "${item}")
    get_target_property(deps "${item}" INTERFACE_LINK_LIBRARIES)
    if(deps)
      list(APPEND todo ${deps})
    endif()
  endwhile()
  list(REMOVE_ITEM seen ${target})
  set(${out_var} ${seen} PARENT_SCOPE)
endfunction()
