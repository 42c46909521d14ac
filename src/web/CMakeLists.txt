# lvmagp_web: `lvmagp web`, an HTTP server that observes the actors' replies (lvmagp::view) and
# serves one live page; the page's files are compiled in (web/assets.hpp, cmake/embed_assets.cmake).
find_package(PNG REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/embed_assets.cmake)
lvmagp_library(web DEPENDS lvmagp::view lvmagp::image lvmagp::actor httplib::httplib PNG::PNG)
lvmagp_embed_assets(lvmagp_web DIR ${CMAKE_CURRENT_SOURCE_DIR}/assets)
