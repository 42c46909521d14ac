lvmagp_library(instruments DEPENDS lvmagp::devices lvmagp::actor lvmagp::sim httplib::httplib)
