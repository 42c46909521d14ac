#include "image/detect.hpp"

#include <fmt/format.h>

namespace lvmagp::image {

std::string DetectionList::brief() const {
  return fmt::format("{} detections ({} rejected sharp/hot, {} round, {} peak; {} on lines)",
                     stars.size(), n_rejected_sharp, n_rejected_round, n_rejected_peak, n_on_lines);
}

std::string_view to_string(DetectorKind kind) {
  return kind == DetectorKind::kSep ? "sep" : "daofind";
}

core::Result<DetectorKind> parse_detector_kind(std::string_view name) {
  if (name == "daofind") return DetectorKind::kDaofind;
  if (name == "sep") return DetectorKind::kSep;
  return core::fail(core::ErrorCode::kInvalidArgument,
                    fmt::format("detector '{}' is not one of daofind, sep", name));
}

}  // namespace lvmagp::image
