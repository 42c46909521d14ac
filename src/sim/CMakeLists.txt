lvmagp_library(sim DEPENDS lvmagp::astrometry lvmagp::optics)
