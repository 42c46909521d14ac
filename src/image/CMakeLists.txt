lvmagp_library(image DEPENDS lvmagp::core PkgConfig::CFITSIO Eigen3::Eigen Ceres::ceres sep::sep nanoflann::nanoflann)
