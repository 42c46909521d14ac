lvmagp_library(control DEPENDS lvmagp::astrometry lvmagp::optics)
