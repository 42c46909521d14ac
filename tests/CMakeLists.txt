# One GoogleTest binary per library, from tests/<lib>/*_test.cpp; each links only that library
# (and so only the layers below it).
foreach(lib core image astrometry optics control actor sim devices instruments sim_devices)
  lvmagp_tests(${lib})
endforeach()
# The guider's tests drive it over the simulator-backed drivers, which agp itself never links.
lvmagp_tests(agp DEPENDS lvmagp::sim_devices)
lvmagp_tests(apps DEPENDS lvmagp_app)
# RabbitMQ end-to-end tests of the actors: lvmagp_actor_broker_tests, CTest label "broker".
add_subdirectory(actor)
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  add_subdirectory(fuzz)
endif()
