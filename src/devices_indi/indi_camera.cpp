#include "devices_indi/indi_camera.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "image/fits.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::devices_indi {

using core::ErrorCode;
using devices::Frame;

namespace {
constexpr const char* kExposure = "CCD_EXPOSURE";
constexpr const char* kExposureValue = "CCD_EXPOSURE_VALUE";
constexpr const char* kBlob = "CCD1";

const char* frame_type(devices::ImageType t) {
  switch (t) {
    case devices::ImageType::kBias:
      return "FRAME_BIAS";
    case devices::ImageType::kDark:
      return "FRAME_DARK";
    case devices::ImageType::kFlat:
      return "FRAME_FLAT";
    default:
      return "FRAME_LIGHT";
  }
}

image::ImageU16 to_u16(const image::ImageF& in) {
  image::ImageU16 out(in.width(), in.height());
  for (int y = 0; y < in.height(); ++y)
    for (int x = 0; x < in.width(); ++x) {
      const float v = in.at(x, y);
      out.at(x, y) = static_cast<std::uint16_t>(
          std::isfinite(v) ? std::clamp(std::lround(v), 0L, 65535L) : 0L);
    }
  return out;
}
}  // namespace

core::Status IndiCameraOptions::validate() const {
  if (auto s = link.validate(); !s) return s;
  if (name.empty())
    return core::fail(ErrorCode::kInvalidArgument, "IndiCameraOptions.name is empty");
  if (!(readout_margin_s > 0.0) || !std::isfinite(readout_margin_s))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiCameraOptions.readout_margin_s = {} must be finite and > 0",
                                  readout_margin_s));
  return core::ok();
}

core::Result<std::unique_ptr<IndiCamera>> IndiCamera::create(const IndiCameraOptions& options,
                                                             actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto link = IndiLink::create(options.link, executor);
  if (!link) return tl::unexpected(link.error());
  return std::unique_ptr<IndiCamera>(new IndiCamera(options, std::move(*link), executor));
}

IndiCamera::IndiCamera(const IndiCameraOptions& options, std::unique_ptr<IndiLink> link,
                       actor::Executor& executor)
    : options_(options), link_(std::move(link)), ex_(executor) {}

const std::string& IndiCamera::name() const {
  return options_.name;
}

devices::Async<devices::CameraState> IndiCamera::status() {
  devices::CameraState st;
  st.camera = options_.name;
  st.exposing = exposing_;
  st.temperature_degc = std::nan("");
  if (exposing_) co_return st;
  auto c = link_->ensure_connected();
  if (core::Status s = co_await std::move(c); !s) {
    st.fault = s.error().message;
    co_return st;
  }
  if (const IndiProperty* t = link_->property("CCD_TEMPERATURE"))
    if (auto it = t->elements.find("CCD_TEMPERATURE_VALUE"); it != t->elements.end())
      st.temperature_degc = it->second.value;
  co_return st;
}

// Connected, BLOBs on, uploads to the client, the frame type; *exptime_s what will be sent.
devices::AsyncStatus IndiCamera::prepare(const devices::ExposeRequest& request, double* exptime_s) {
  auto ready = link_->ensure_property(kBlob, "camera");
  if (core::Status s = co_await std::move(ready); !s) co_return s;
  auto e = link_->require(kExposure, kExposureValue);
  if (!e) co_return tl::unexpected(e.error());
  link_->enable_blobs();
  if (const IndiProperty* u = link_->property("UPLOAD_MODE");
      u != nullptr && u->elements.count("UPLOAD_CLIENT") != 0 &&
      !u->elements.at("UPLOAD_CLIENT").on)
    if (auto s = link_->send_switch("UPLOAD_MODE", "UPLOAD_CLIENT"); !s) co_return s;
  if (link_->property("CCD_FRAME_TYPE") != nullptr)
    if (auto s = link_->send_switch("CCD_FRAME_TYPE", frame_type(request.type)); !s) co_return s;
  const IndiElement& el = (*e)->elements.at(kExposureValue);
  *exptime_s = request.type == devices::ImageType::kBias && std::isfinite(el.min)
                   ? el.min
                   : request.exptime_s;
  co_return core::ok();
}

devices::Async<Frame> IndiCamera::take(devices::ExposeRequest request) {
  double exptime_s = request.exptime_s;
  auto ready = prepare(request, &exptime_s);
  if (core::Status s = co_await std::move(ready); !s) co_return tl::unexpected(s.error());
  const std::uint64_t before = link_->property(kBlob)->updates;
  const core::TimePoint start = ex_.now();
  if (auto s = link_->send_numbers(kExposure, {{kExposureValue, exptime_s}}); !s)
    co_return tl::unexpected(s.error());
  auto arrived = link_->wait_for(
      kBlob, [before](const IndiProperty& p) { return p.updates > before && !p.blob.empty(); },
      exptime_s + options_.readout_margin_s, fmt::format("exposing {} s", exptime_s));
  if (core::Status s = co_await std::move(arrived); !s) co_return tl::unexpected(s.error());
  const IndiProperty& blob = *link_->property(kBlob);
  if (blob.blob_format.find(".fits") != 0)
    co_return core::fail(ErrorCode::kParse,
                         fmt::format("camera {} ({}) sent a '{}' image, not FITS", options_.name,
                                     options_.link.where(), blob.blob_format));
  auto fits = image::read_fits_image_from_memory(
      blob.blob, fmt::format("{} BLOB of {}", kBlob, options_.link.where()));
  if (!fits) co_return tl::unexpected(fits.error());
  Frame f;
  f.camera = options_.name;
  f.frame_number = ++frames_;
  f.exptime_s = exptime_s;
  f.image = to_u16(fits->pixels);
  f.header = std::move(fits->header);
  f.start = start;
  if (auto t = image::date_obs(f.header); t && *t)
    if (auto tp = (*t)->to_time_point()) f.start = *tp;
  f.header.set("CAMNAME", options_.name, "Camera name");
  f.header.set("EXPTIME", exptime_s, "Exposure time of single integration [s]");
  co_return f;
}

devices::Async<Frame> IndiCamera::expose(devices::ExposeRequest request) {
  if (!std::isfinite(request.exptime_s) || request.exptime_s < 0.0)
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("ExposeRequest.exptime_s = {} of camera {} must be finite and "
                                     ">= 0",
                                     request.exptime_s, options_.name));
  if (exposing_)
    co_return core::fail(ErrorCode::kBusy,
                         fmt::format("camera {} is already exposing", options_.name));
  exposing_ = true;
  auto op = take(request);
  auto f = co_await std::move(op);
  exposing_ = false;
  co_return f;
}

}  // namespace lvmagp::devices_indi
