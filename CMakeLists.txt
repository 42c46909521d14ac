cmake_minimum_required(VERSION 3.25)
project(lvmagp VERSION 0.1.0 LANGUAGES C CXX)

# lvmagp: acquisition, focusing and guiding for multi-telescope observatories.
# One folder under src/ is one library (lvmagp_<folder>); layers only link downwards:
# core -> image -> astrometry/optics -> control -> actor -> devices -> instruments -> agp -> apps;
# sim (over astrometry/optics) is linked only by sim_devices (over instruments) and the apps.

option(LVMAGP_BUILD_TESTS "Build the GoogleTest suites under tests/" ON)
option(LVMAGP_BUILD_BENCH "Build the Google Benchmark programs under bench/" OFF)
option(LVMAGP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

include(cmake/dependencies.cmake)
include(cmake/lvmagp.cmake)

add_subdirectory(src)
add_subdirectory(apps)
if(LVMAGP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LVMAGP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
