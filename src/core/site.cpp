#include "core/site.hpp"

#include <algorithm>
#include <cctype>

namespace lvmagp::core {

Site lco() {
  return Site{"lco", Angle::from_deg(-29.01091), Angle::from_deg(-70.70056), 2280.0};
}

Site khao() {
  return Site{"khao", Angle::from_deg(37.0 + 14.0 / 60 + 20.7 / 3600),
              Angle::from_deg(127.0 + 4.0 / 60 + 56.1 / 3600), 119.0};
}

std::vector<std::string> site_names() { return {"lco", "khao"}; }

Result<Site> site_by_name(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "lco") return lco();
  if (lower == "khao") return khao();
  return fail(ErrorCode::kNotFound, "unknown site '" + std::string(name) + "' (known: lco, khao)");
}

}  // namespace lvmagp::core
