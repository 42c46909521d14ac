lvmagp_library(devices_indi DEPENDS lvmagp::devices lvmagp::actor lvmagp::core PkgConfig::INDI ${INDI_CLIENT_LIBRARY})
