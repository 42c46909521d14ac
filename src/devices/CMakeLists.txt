lvmagp_library(devices DEPENDS lvmagp::actor lvmagp::image httplib::httplib)
