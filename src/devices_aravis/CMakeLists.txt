lvmagp_library(devices_aravis DEPENDS lvmagp::devices lvmagp::core PkgConfig::ARAVIS)
