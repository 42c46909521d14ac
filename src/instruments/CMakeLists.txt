lvmagp_library(instruments DEPENDS lvmagp::devices lvmagp::actor)
