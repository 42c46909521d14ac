lvmagp_library(core DEPENDS PkgConfig::ERFA yaml-cpp fmt::fmt spdlog::spdlog tl::expected Threads::Threads)
