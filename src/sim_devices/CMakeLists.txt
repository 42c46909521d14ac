# The device drivers, the fake PWI4 server and the instrument actors over the simulated
# observatory: kept out of devices and instruments so that a hardware build links no simulator.
lvmagp_library(sim_devices DEPENDS lvmagp::devices lvmagp::instruments lvmagp::sim lvmagp::actor httplib::httplib)
