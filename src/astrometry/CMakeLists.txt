lvmagp_library(astrometry DEPENDS lvmagp::image PkgConfig::WCSLIB PkgConfig::CHEALPIX nanoflann::nanoflann astrometry::astrometry
  nlohmann_json::nlohmann_json)
