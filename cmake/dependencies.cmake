# Every third-party dependency comes from Debian 12 packages (scripts/setup.sh installs them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ERFA REQUIRED IMPORTED_TARGET erfa)
pkg_check_modules(CFITSIO REQUIRED IMPORTED_TARGET cfitsio)
pkg_check_modules(WCSLIB REQUIRED IMPORTED_TARGET wcslib)
pkg_check_modules(CHEALPIX REQUIRED IMPORTED_TARGET chealpix)
pkg_check_modules(RABBITMQ REQUIRED IMPORTED_TARGET librabbitmq)
# GigE Vision cameras (devices_aravis); Debian 12 ships Aravis 0.8.26.
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
# INDI devices (devices_indi): Debian 12 ships libindi 1.9.9; its pkg-config file names no client
# library, so libindiclient is found here.
pkg_check_modules(INDI REQUIRED IMPORTED_TARGET libindi)
find_library(INDI_CLIENT_LIBRARY indiclient REQUIRED)

find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(RapidJSON REQUIRED)
find_package(tl-expected REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)

# SEP ships a header and a shared library, no CMake or pkg-config file.
find_path(SEP_INCLUDE_DIR sep.h REQUIRED)
find_library(SEP_LIBRARY sep REQUIRED)
add_library(sep::sep UNKNOWN IMPORTED)
set_target_properties(sep::sep PROPERTIES IMPORTED_LOCATION ${SEP_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES ${SEP_INCLUDE_DIR})

# nanoflann and asio are header-only in Debian.
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
add_library(nanoflann::nanoflann INTERFACE IMPORTED)
set_target_properties(nanoflann::nanoflann PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${NANOFLANN_INCLUDE_DIR})
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
add_library(asio::asio INTERFACE IMPORTED)
set_target_properties(asio::asio PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${ASIO_INCLUDE_DIR}
  INTERFACE_COMPILE_DEFINITIONS "ASIO_STANDALONE;ASIO_NO_DEPRECATED")
target_link_libraries(asio::asio INTERFACE Threads::Threads)
# Debian's cpp-httplib 0.11 is split: httplib.h declares, libcpp-httplib.so defines, and the class
# layouts depend on the macros it was built with (OpenSSL, zlib, Brotli support), so the header
# is compiled with its pkg-config Cflags: httplib::httplib carries them and the library.
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
target_link_libraries(PkgConfig::CPP_HTTPLIB INTERFACE Threads::Threads)
add_library(httplib::httplib ALIAS PkgConfig::CPP_HTTPLIB)

# libastrometry (astrometry.net's C library), for reading index files and the solver backend.
find_path(ASTROMETRY_INCLUDE_DIR astrometry/starkd.h REQUIRED)
find_library(ASTROMETRY_LIBRARY astrometry REQUIRED)
add_library(astrometry::astrometry UNKNOWN IMPORTED)
set_target_properties(astrometry::astrometry PROPERTIES IMPORTED_LOCATION ${ASTROMETRY_LIBRARY}
  INTERFACE_INCLUDE_DIRECTORIES "${ASTROMETRY_INCLUDE_DIR};${ASTROMETRY_INCLUDE_DIR}/astrometry")

if(LVMAGP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(LVMAGP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
