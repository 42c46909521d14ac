# One GoogleTest binary per library, from tests/<lib>/*_test.cpp; each links only that library
# (and so only the layers below it).
foreach(lib core image astrometry optics control actor sim devices instruments agp)
  lvmagp_tests(${lib})
endforeach()
lvmagp_tests(apps DEPENDS lvmagp_app)
# RabbitMQ end-to-end tests of the actors: lvmagp_actor_broker_tests, CTest label "broker".
add_subdirectory(actor)
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  add_subdirectory(fuzz)
endif()
