# One GoogleTest binary per library, from tests/<lib>/*_test.cpp; each links only that library
# (and so only the layers below it).
foreach(lib core image astrometry optics control actor sim devices instruments sim_devices)
  lvmagp_tests(${lib})
endforeach()
# The Aravis driver and lvm.<tel>.agcam over it against Aravis' fake GigE camera, which binds
# 127.0.0.1:3956: one test at a time.
lvmagp_tests(devices_aravis DEPENDS lvmagp::instruments PROPERTIES RESOURCE_LOCK aravis_fake_camera)
# agcam_broker_test.cpp runs `lvmagp actor agcam --driver aravis` over a private RabbitMQ.
add_dependencies(lvmagp_devices_aravis_tests lvmagp)
target_compile_definitions(lvmagp_devices_aravis_tests PRIVATE LVMAGP_CLI="$<TARGET_FILE:lvmagp>")
# The INDI drivers against indiserver and INDI's simulators (each test its own server and port).
lvmagp_tests(devices_indi DEPENDS lvmagp::instruments lvmagp::actor)
# indi_broker_test.cpp runs `lvmagp actor pwi --driver indi` over a private RabbitMQ.
add_dependencies(lvmagp_devices_indi_tests lvmagp)
target_compile_definitions(lvmagp_devices_indi_tests PRIVATE LVMAGP_CLI="$<TARGET_FILE:lvmagp>")
# The guider's tests drive it over the simulator-backed drivers, which agp itself never links.
# COST: these suites hold most of the long tests; they start before the short ones under -j.
lvmagp_tests(agp DEPENDS lvmagp::sim_devices PROPERTIES COST 10)
lvmagp_tests(apps DEPENDS lvmagp_app PROPERTIES COST 10)
# The view's SVG plots are read back with libxml2; the web server's tests read its PNG frames
# with libpng and load its page in Debian's chromium (headless).
find_package(LibXml2 REQUIRED)
lvmagp_tests(view DEPENDS LibXml2::LibXml2)
lvmagp_tests(web DEPENDS lvmagp::image PROPERTIES COST 10)
# browser_test.cpp runs `lvmagp demo --web` and loads its page in chromium.
add_dependencies(lvmagp_web_tests lvmagp)
target_compile_definitions(lvmagp_web_tests PRIVATE LVMAGP_CLI="$<TARGET_FILE:lvmagp>")
# survey_test.cpp runs the lvmagp binary itself: `lvmagp survey` spawns its own executable.
add_dependencies(lvmagp_apps_tests lvmagp)
target_compile_definitions(lvmagp_apps_tests PRIVATE LVMAGP_CLI="$<TARGET_FILE:lvmagp>")
# What every library but sim and sim_devices links, one "lib: target target ..." line each, for
# tests/devices/no_simulator_test.cpp (no simulator in a hardware build).
set(link_closures "")
file(GLOB lib_dirs LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/src/*)
foreach(dir ${lib_dirs})
  get_filename_component(lib ${dir} NAME)
  if(TARGET lvmagp_${lib} AND NOT lib MATCHES "^(sim|sim_devices)$")
    lvmagp_link_closure(lvmagp_${lib} closure)
    list(JOIN closure " " closure)
    string(APPEND link_closures "${lib}: ${closure}\n")
  endif()
endforeach()
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/tests/link_closures.txt CONTENT "${link_closures}" @ONLY)
# RabbitMQ end-to-end tests of the actors: lvmagp_actor_broker_tests, CTest label "broker".
add_subdirectory(actor)
# lvmgort driving lvmagp's actors (Python, over a private broker), CTest label "gort".
add_subdirectory(gort)
# Guiding through faults injected by `lvmagp run --faults` (Python, over a private broker),
# CTest label "faults".
add_subdirectory(faults)
# The guider's sequence on INDI's simulators (a shell test over a private broker).
add_subdirectory(indi_sequence)
if(CMAKE_CXX_COMPILER_ID MATCHES Clang)
  add_subdirectory(fuzz)
endif()
