#include "devices_indi/indi_mount.hpp"

#include <erfa.h>

#include <numbers>

#include <fmt/format.h>

#include "core/angle.hpp"
#include "core/observed.hpp"
#include "core/time.hpp"

// GCC 12 at -O2 reports a false -Wmismatched-new-delete on asio coroutine frames.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace lvmagp::devices_indi {

using core::Angle;
using core::ErrorCode;
using devices::MountState;

namespace {

constexpr const char* kCoord = "EQUATORIAL_EOD_COORD";
constexpr const char* kPulseWe = "TELESCOPE_TIMED_GUIDE_WE";
constexpr const char* kPulseNs = "TELESCOPE_TIMED_GUIDE_NS";
constexpr double kSiderealArcsecPerS = 15.041067;
constexpr double kLongestPulseMs = 10000.0;  // INDI's limit is 60000

bool settled(const IndiProperty& p) {
  return p.state == IndiState::kOk || p.state == IndiState::kIdle;
}

core::Result<core::ObservationContext> context_at(const core::Site& site, core::TimePoint t) {
  auto time = core::Time::from_time_point(t);
  if (!time) return tl::unexpected(time.error());
  return core::ObservationContext::make(*time, site);
}

// JNow (equinox-based apparent) -> ICRS: CIRS RA = apparent RA + the equation of the origins.
core::SkyPosition apparent_to_icrs(const core::ObservationContext& ctx, Angle ra, Angle dec) {
  eraASTROM astrom = ctx.astrom();
  double rc = 0.0, dc = 0.0;
  eraAticq(ra.rad() + ctx.equation_of_origins().rad(), dec.rad(), &astrom, &rc, &dc);
  return {Angle::from_rad(rc).wrap_0_360(), Angle::from_rad(dc)};
}

}  // namespace

core::Status IndiMountOptions::validate() const {
  if (auto s = link.validate(); !s) return s;
  if (!(min_altitude_deg >= -90.0 && min_altitude_deg < 90.0))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiMountOptions.min_altitude_deg = {} must be in [-90, 90)",
                                  min_altitude_deg));
  if (!(slew_timeout_s > 0.0) || !std::isfinite(slew_timeout_s))
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("IndiMountOptions.slew_timeout_s = {} must be finite and > 0", slew_timeout_s));
  if (!std::isfinite(field_angle_deg))
    return core::fail(ErrorCode::kInvalidArgument,
                      "IndiMountOptions.field_angle_deg is not finite");
  if (!(goto_tolerance_deg > 0.0) || !std::isfinite(goto_tolerance_deg))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiMountOptions.goto_tolerance_deg = {} must be finite and > 0",
                                  goto_tolerance_deg));
  if (!(pulse_guide_max_arcsec >= 0.0) || !std::isfinite(pulse_guide_max_arcsec))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiMountOptions.pulse_guide_max_arcsec = {} must be finite and "
                                  ">= 0",
                                  pulse_guide_max_arcsec));
  return core::ok();
}

core::Result<std::unique_ptr<IndiMount>> IndiMount::create(const IndiMountOptions& options,
                                                           actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  auto link = IndiLink::create(options.link, executor);
  if (!link) return tl::unexpected(link.error());
  return std::unique_ptr<IndiMount>(new IndiMount(options, std::move(*link), executor));
}

IndiMount::IndiMount(const IndiMountOptions& options, std::unique_ptr<IndiLink> link,
                     actor::Executor& executor)
    : options_(options), link_(std::move(link)), ex_(executor) {}

devices::AsyncStatus IndiMount::ready() {
  auto r = link_->ensure_property(kCoord, "telescope mount");
  co_return co_await std::move(r);
}

core::Result<MountState> IndiMount::read() const {
  auto p = link_->require(kCoord, "RA");
  if (!p) return tl::unexpected(p.error());
  auto ctx = context_at(options_.site, ex_.now());
  if (!ctx) return tl::unexpected(ctx.error());
  const auto& el = (*p)->elements;
  const double dec_deg = el.count("DEC") ? el.at("DEC").value : std::nan("");
  MountState st;
  st.timestamp = ex_.now();
  st.connected = link_->connected();
  st.slewing = (*p)->state == IndiState::kBusy;
  if (const IndiProperty* t = link_->property("TELESCOPE_TRACK_STATE"))
    if (auto it = t->elements.find("TRACK_ON"); it != t->elements.end())
      st.tracking = it->second.on;
  st.j2000 = apparent_to_icrs(*ctx, Angle::from_hours(el.at("RA").value), Angle::from_deg(dec_deg));
  if (auto place = ctx->icrs_to_observed(core::IcrsStar{st.j2000.ra, st.j2000.dec})) {
    st.altitude = place->alt;
    st.azimuth = place->az;
  }
  st.field_angle = Angle::from_deg(options_.field_angle_deg);
  st.axis0.enabled = st.axis1.enabled = st.connected;
  st.axis0.position_deg = el.at("RA").value * 15.0;
  st.axis1.position_deg = dec_deg;
  st.offset_ra_arcsec = off_ra_;
  st.offset_dec_arcsec = off_dec_;
  return st;
}

devices::Async<MountState> IndiMount::status() {
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return tl::unexpected(s.error());
  co_return read();
}

devices::AsyncStatus IndiMount::slew_to(core::SkyPosition target) {
  if (!(std::abs(target.dec.deg()) <= 90.0) || !std::isfinite(target.ra.deg()))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("mount {}: target Dec {} deg is outside [-90, 90]",
                                     options_.link.where(), target.dec.deg()));
  auto ctx = context_at(options_.site, ex_.now());
  if (!ctx) co_return tl::unexpected(ctx.error());
  auto place = ctx->icrs_to_observed(core::IcrsStar{target.ra, target.dec});
  if (!place) co_return tl::unexpected(place.error());
  if (place->alt.deg() < options_.min_altitude_deg)
    co_return core::fail(
        ErrorCode::kOutOfRange,
        fmt::format("mount {}: target altitude {:.1f} deg is below the altitude "
                    "limit {} deg; nothing was sent",
                    options_.link.where(), place->alt.deg(), options_.min_altitude_deg));
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return s;
  if (parked()) {
    auto unparked = unpark();
    if (core::Status s = co_await std::move(unparked); !s) co_return s;
  }
  const double ra_h = place->ra_app.wrap_0_360().hours(), dec = place->dec_app.deg();
  const std::uint64_t stops = stops_;
  for (int attempt = 0;; ++attempt) {
    auto moved = goto_apparent(ra_h, dec);
    if (core::Status s = co_await std::move(moved); !s) co_return s;
    const double off_deg = distance_from_deg(ra_h, dec);
    if (!(off_deg > options_.goto_tolerance_deg) || stops_ != stops) co_return core::ok();
    if (attempt == 1) {
      const std::string& said = link_->last_message();
      co_return core::fail(ErrorCode::kUnavailable,
                           fmt::format("mount {}: the goto ended {:.2f} deg from its target "
                                       "twice (tolerance {} deg){}{}",
                                       options_.link.where(), off_deg, options_.goto_tolerance_deg,
                                       said.empty() ? "" : "; the device said: ", said));
    }
  }
}

// One goto to the apparent place; done when the device reports it settled.
devices::AsyncStatus IndiMount::goto_apparent(double ra_h, double dec_deg) {
  if (auto s = link_->send_switch("ON_COORD_SET", "TRACK"); !s) co_return s;
  // Every update counted after this one answers the command or comes later.
  const std::uint64_t sent = link_->property(kCoord)->updates;
  if (auto s = link_->send_numbers(kCoord, {{"RA", ra_h}, {"DEC", dec_deg}}); !s) co_return s;
  // The mount reports Busy from the command on; wait for its answer, then for the end.
  auto started = link_->wait_for(
      kCoord, [sent](const IndiProperty& p) { return p.updates > sent; }, 10.0,
      "waiting for the mount to take the goto");
  if (core::Status s = co_await std::move(started); !s) co_return s;
  // Alert (a goto the mount refused or could not finish) fails with the device's message.
  auto moved = link_->wait_for(
      kCoord, [](const IndiProperty& p) { return settled(p); }, options_.slew_timeout_s, "slewing");
  co_return co_await std::move(moved);
}

// The reported place's distance from an apparent place, deg (NaN without a reported place).
double IndiMount::distance_from_deg(double ra_h, double dec_deg) const {
  const IndiProperty* p = link_->property(kCoord);
  if (p == nullptr || !p->elements.count("RA") || !p->elements.count("DEC")) return std::nan("");
  return core::separation(Angle::from_hours(p->elements.at("RA").value),
                          Angle::from_deg(p->elements.at("DEC").value), Angle::from_hours(ra_h),
                          Angle::from_deg(dec_deg))
      .deg();
}

bool IndiMount::parked() const {
  const IndiProperty* park = link_->property("TELESCOPE_PARK");
  return park != nullptr && park->elements.count("PARK") != 0 && park->elements.at("PARK").on;
}

// A parked INDI mount refuses every motion: a goto unparks it first, as PWI4 does.
devices::AsyncStatus IndiMount::unpark() {
  if (auto s = link_->send_switch("TELESCOPE_PARK", "UNPARK"); !s) co_return s;
  auto done = link_->wait_for(
      "TELESCOPE_PARK",
      [](const IndiProperty& p) {
        return p.state != IndiState::kBusy && p.elements.count("UNPARK") != 0 &&
               p.elements.at("UNPARK").on;
      },
      options_.link.connect_timeout_s, "unparking");
  co_return co_await std::move(done);
}

devices::AsyncStatus IndiMount::goto_ra_dec_j2000(core::SkyPosition target) {
  auto slew = slew_to(target);
  if (core::Status s = co_await std::move(slew); !s) co_return s;
  target_ = target;
  off_ra_ = off_dec_ = 0.0;
  co_return core::ok();
}

devices::AsyncStatus IndiMount::goto_alt_az(Angle altitude, Angle azimuth) {
  auto ctx = context_at(options_.site, ex_.now());
  if (!ctx) co_return tl::unexpected(ctx.error());
  auto icrs = ctx->observed_to_icrs(core::AzAlt{azimuth, altitude});
  if (!icrs) co_return tl::unexpected(icrs.error());
  auto go = goto_ra_dec_j2000(*icrs);
  if (core::Status s = co_await std::move(go); !s) co_return s;
  auto off = set_tracking(false);
  co_return co_await std::move(off);
}

devices::AsyncStatus IndiMount::offset(const devices::MountOffset& o) {
  if (!target_)
    co_return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("mount {}: an offset needs a goto first", options_.link.where()));
  const double east = o.ra_arcsec + o.axis0_arcsec;
  const double north = o.dec_arcsec + o.axis1_arcsec;
  if (!std::isfinite(east) || !std::isfinite(north))
    co_return core::fail(ErrorCode::kInvalidArgument,
                         fmt::format("mount {}: offset ({}, {}) arcsec is not finite",
                                     options_.link.where(), east, north));
  // From where the mount points, not from the goto's target: a goto ends where the mount's own
  // pointing put it (INDI's telescope simulator stops up to minutes of arc off after a long
  // slew), and an offset must move the field by what it says.
  auto st_op = status();
  auto st = co_await std::move(st_op);
  if (!st) co_return tl::unexpected(st.error());
  const core::SkyPosition here = st->j2000;
  const double cos_dec = std::max(1e-6, std::cos(here.dec.rad()));
  // Pulses within kLongestPulseMs each (a pulse's length grows as 1/cos Dec).
  if (std::max(std::abs(east), std::abs(north)) <= options_.pulse_guide_max_arcsec &&
      pulse_ms(0, east / cos_dec) <= kLongestPulseMs && link_->property(kPulseWe) != nullptr &&
      link_->property(kPulseNs) != nullptr) {
    auto pulse = pulse_guide(east / cos_dec, north);
    if (core::Status s = co_await std::move(pulse); !s) co_return s;
  } else {
    const core::SkyPosition moved{here.ra + Angle::from_arcsec(east / cos_dec),
                                  here.dec + Angle::from_arcsec(north)};
    auto slew = slew_to(moved);
    if (core::Status s = co_await std::move(slew); !s) co_return s;
  }
  off_ra_ += east;
  off_dec_ += north;
  co_return core::ok();
}

// Timed guide pulses (the guider interface's TELESCOPE_TIMED_GUIDE_WE/NS, as PHD2 and Ekos guide
// through INDI) at the mount's GUIDE_RATE (a fraction of sidereal, 0.5 when it has none): RA and
// Dec in arcsec of each axis, one axis after the other. Which way a pulse moves the sky depends
// on the mount (a German mount's Dec reverses across the pole): each axis' sense is learnt from
// the place the mount reports after a pulse large enough to show (INDI publishes RA in steps of
// 0.1 s of time), and a pulse that went the wrong way is taken back and sent again, twice.
devices::AsyncStatus IndiMount::pulse_guide(double ra_arcsec, double dec_arcsec) {
  // Large enough to show in the reported place: 3" of RA, 0.5" of Dec.
  constexpr double kShowsArcsec[2] = {3.0, 0.5};
  const double wanted[2] = {ra_arcsec, dec_arcsec};
  for (int axis = 0; axis < 2; ++axis) {
    const core::Result<MountState> before = read();
    const IndiProperty* coord = link_->property(kCoord);
    const std::uint64_t published = coord != nullptr ? coord->updates : 0;
    auto pulse = pulse_axis(axis, wanted[axis] * pulse_sense_[axis]);
    if (core::Status s = co_await std::move(pulse); !s) co_return s;
    // Only a tracking mount at rest tells the pulse's own motion apart.
    if (!before || !before->tracking || before->slewing ||
        std::abs(wanted[axis]) < kShowsArcsec[axis])
      continue;
    // The place is published in the same poll as the pulse's end; a moment for it to arrive.
    auto pause = actor::sleep_for(ex_, std::chrono::milliseconds(300));
    if (core::Status s = co_await std::move(pause); !s) co_return s;
    coord = link_->property(kCoord);
    const core::Result<MountState> after = read();
    if (!after || coord == nullptr || coord->updates == published) continue;
    const double moved = axis == 0 ? (after->j2000.ra - before->j2000.ra).wrap_pm180().arcsec()
                                   : after->j2000.dec.arcsec() - before->j2000.dec.arcsec();
    // The pulse the wrong way: about its own size (not a push from elsewhere, not a slew).
    const double ratio = -moved / wanted[axis];
    if (!(ratio > 0.5 && ratio < 2.0)) continue;
    pulse_sense_[axis] = -pulse_sense_[axis];
    auto again = pulse_axis(axis, 2.0 * wanted[axis] * pulse_sense_[axis]);
    if (core::Status s = co_await std::move(again); !s) co_return s;
  }
  co_return core::ok();
}

// How long a pulse of `arcsec` on an axis (0 RA, 1 Dec) lasts at the mount's GUIDE_RATE (a
// fraction of sidereal; 0.5 without one), ms.
double IndiMount::pulse_ms(int axis, double arcsec) const {
  double rate = 0.5;
  if (const IndiProperty* p = link_->property("GUIDE_RATE")) {
    auto it = p->elements.find(axis == 0 ? "GUIDE_RATE_WE" : "GUIDE_RATE_NS");
    if (it != p->elements.end() && it->second.value > 0.0) rate = it->second.value;
  }
  return std::round(std::abs(arcsec) / (rate * kSiderealArcsecPerS) * 1000.0);
}

// One axis' pulse (0 RA: E/W, 1 Dec: N/S) of `arcsec` at the guide rate; waits for its end.
devices::AsyncStatus IndiMount::pulse_axis(int axis, double arcsec) {
  const char* property = axis == 0 ? kPulseWe : kPulseNs;
  const char* plus = axis == 0 ? "TIMED_GUIDE_E" : "TIMED_GUIDE_N";
  const char* minus = axis == 0 ? "TIMED_GUIDE_W" : "TIMED_GUIDE_S";
  const double ms = pulse_ms(axis, arcsec);
  if (ms < 1.0) co_return core::ok();
  const std::string sent = arcsec > 0 ? plus : minus;
  const std::string other = arcsec > 0 ? minus : plus;
  const IndiProperty* before = link_->property(property);
  const std::uint64_t sent_at = before != nullptr ? before->updates : 0;
  if (auto s = link_->send_numbers(property, {{sent, ms}, {other, 0.0}}); !s) co_return s;
  // Busy while the pulse runs, Idle (GuiderInterface::GuideComplete) or Ok after. The property
  // still reads so from before until the server's Busy arrives, so the wait starts once the
  // pulse's time (and a margin for the server's echo) has passed.
  auto pause = actor::sleep_for(ex_, std::chrono::duration_cast<core::Duration>(
                                         std::chrono::duration<double>(ms / 1000.0 + 0.2)));
  if (core::Status s = co_await std::move(pause); !s) co_return s;
  auto done = link_->wait_for(
      property, [sent_at](const IndiProperty& p) { return p.updates > sent_at && settled(p); },
      options_.link.connect_timeout_s, fmt::format("a {} ms {} pulse", ms, sent));
  co_return co_await std::move(done);
}

devices::AsyncStatus IndiMount::wait_settled(double, double timeout_s) {
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return s;
  auto done = link_->wait_for(
      kCoord, [](const IndiProperty& p) { return settled(p); }, timeout_s, "settling");
  co_return co_await std::move(done);
}

devices::AsyncStatus IndiMount::set_tracking(bool on) {
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return s;
  if (auto s = link_->send_switch("TELESCOPE_TRACK_STATE", on ? "TRACK_ON" : "TRACK_OFF"); !s)
    co_return s;
  auto done = link_->wait_for(
      "TELESCOPE_TRACK_STATE",
      // INDI shows a mount that tracks as Busy.
      [on](const IndiProperty& p) { return p.elements.at("TRACK_ON").on == on; },
      options_.link.connect_timeout_s, on ? "starting to track" : "stopping the tracking");
  co_return co_await std::move(done);
}

devices::AsyncStatus IndiMount::park() {
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return s;
  if (auto s = link_->send_switch("TELESCOPE_PARK", "PARK"); !s) co_return s;
  auto done = link_->wait_for(
      "TELESCOPE_PARK",
      [](const IndiProperty& p) { return p.state == IndiState::kOk && p.elements.at("PARK").on; },
      options_.slew_timeout_s, "parking");
  if (core::Status s = co_await std::move(done); !s) co_return s;
  target_.reset();
  co_return core::ok();
}

devices::AsyncStatus IndiMount::stop() {
  ++stops_;
  auto r = ready();
  if (core::Status s = co_await std::move(r); !s) co_return s;
  co_return link_->send_switch("TELESCOPE_ABORT_MOTION", "ABORT");
}

}  // namespace lvmagp::devices_indi
