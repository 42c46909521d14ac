lvmagp_library(sim DEPENDS lvmagp::astrometry lvmagp::control lvmagp::optics)
