lvmagp_library(actor DEPENDS lvmagp::core PkgConfig::RABBITMQ asio::asio RapidJSON nlohmann_json::nlohmann_json)
