lvmagp_library(agp DEPENDS lvmagp::devices lvmagp::control lvmagp::actor lvmagp::image lvmagp::astrometry lvmagp::optics)
