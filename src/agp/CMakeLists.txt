lvmagp_library(agp DEPENDS lvmagp::devices lvmagp::control lvmagp::actor)
