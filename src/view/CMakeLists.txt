lvmagp_library(view DEPENDS lvmagp::actor lvmagp::core)
