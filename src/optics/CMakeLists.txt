lvmagp_library(optics DEPENDS lvmagp::core Eigen3::Eigen Ceres::ceres)
