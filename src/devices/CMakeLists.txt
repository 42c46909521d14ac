lvmagp_library(devices DEPENDS lvmagp::actor lvmagp::sim lvmagp::image httplib::httplib)
