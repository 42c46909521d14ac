# Debian's RapidJSONConfig.cmake only sets RAPIDJSON_INCLUDE_DIRS (no imported target), so a bare
# "RapidJSON" here became -lRapidJSON at link time. Header-only: an interface target is enough.
if(NOT TARGET RapidJSON)
  add_library(RapidJSON INTERFACE IMPORTED GLOBAL)
  set_target_properties(RapidJSON PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${RAPIDJSON_INCLUDE_DIRS}")
endif()
lvmagp_library(actor DEPENDS lvmagp::core PkgConfig::RABBITMQ asio::asio RapidJSON nlohmann_json::nlohmann_json)
