# Debian's cpp-httplib 0.11 is split: httplib.h declares, libcpp-httplib.so defines, and the
# class layouts depend on the macros it was built with (OpenSSL, zlib, Brotli support), so the
# header must be compiled with its pkg-config Cflags. The httplib::httplib target of
# cmake/dependencies.cmake carries only the include directory.
pkg_check_modules(LVMAGP_CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
lvmagp_library(devices DEPENDS lvmagp::actor lvmagp::sim lvmagp::image httplib::httplib
               PkgConfig::LVMAGP_CPP_HTTPLIB)
