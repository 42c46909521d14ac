#include "view/guide_log.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>

#include <fmt/format.h>

namespace lvmagp::view {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool known(const std::optional<double>& v) {
  return v && std::isfinite(*v);
}

std::string one_line(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  std::replace(text.begin(), text.end(), '\r', ' ');
  return text;
}

// The DROP row's quoted info column: phdlogview splits rows at every comma, drops the first and
// last character as quotes, and reads rows into a 256-byte buffer, so no commas or quotes and at
// most 100 bytes (cut before a UTF-8 continuation byte).
std::string drop_field(std::string text) {
  text = one_line(std::move(text));
  std::replace(text.begin(), text.end(), ',', ';');
  std::replace(text.begin(), text.end(), '"', '\'');
  if (text.size() > 100) {
    std::size_t cut = 100;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text.resize(cut);
  }
  return text;
}

// The scale as the header writes it (%.2f): distances use that value, so phdlogview's
// pixels * "Pixel scale" gives back lvmagp's arcsec. nullopt when "unspecified".
std::optional<double> written_scale(double scale_arcsec_per_px) {
  if (!std::isfinite(scale_arcsec_per_px)) return std::nullopt;
  const double written = std::round(scale_arcsec_per_px * 100.0) / 100.0;
  return written > 0.0 ? std::optional<double>(written) : std::nullopt;
}

// Start and end of a section, Unix s; nullopt when it has no start (section not written).
std::optional<std::pair<double, double>> section_times(const GuideLogSection& s) {
  double start = s.start_unix_s;
  for (const GuidePoint& p : s.points)
    if (!std::isfinite(start) && p.mode == "guide" && std::isfinite(p.t)) start = p.t;
  if (!std::isfinite(start)) return std::nullopt;
  double end = s.end_unix_s;
  if (!std::isfinite(end)) {
    end = start;
    for (const GuidePoint& p : s.points)
      if (std::isfinite(p.t)) end = std::max(end, p.t);
  }
  return std::pair{start, end};
}

// PHD2's PointingInfo() line (guidinglog.cpp); a siderostat has no pier side, hence "N/A".
std::string pointing_line(const GuideLogSection& s) {
  const std::string rotator =
      known(s.rotator_deg)
          ? fmt::format("{:.1f}", std::fmod(std::fmod(*s.rotator_deg, 360.0) + 360.0, 360.0))
          : "N/A";
  std::string line;
  if (known(s.ra_h) && known(s.dec_deg)) {
    const std::string ha = known(s.ha_h) ? fmt::format("{:.2f} hr", *s.ha_h) : "Unknown";
    line = fmt::format("RA = {:.2f} hr, Dec = {:.1f} deg, Hour angle = {}, Pier side = N/A, ",
                       *s.ra_h, *s.dec_deg, ha);
  } else {
    line = "RA/Dec = Unknown, Hour angle = Unknown, Pier side = N/A, ";
  }
  line += "Rotator pos = " + rotator + ", ";
  if (known(s.alt_deg) && known(s.az_deg))
    return line + fmt::format("Alt = {:.1f} deg, Az = {:.1f} deg", *s.alt_deg, *s.az_deg);
  return line + "Alt = Unknown, Az = Unknown";
}

bool has_offset(const GuidePoint& p) {
  return p.measured && std::isfinite(p.ra_arcsec) && std::isfinite(p.dec_arcsec);
}

// "Lock position = ..., Star position = ..., HFD = ... px": the lock position is the origin of the
// sky-aligned pixels, the star is the first measured guide frame's offset, HFD its FWHM (the two
// are equal for a Gaussian star).
std::string lock_line(const GuideLogSection& s, double scale) {
  double x = 0.0, y = 0.0, hfd = 0.0;
  for (const GuidePoint& p : s.points) {
    if (p.mode != "guide" || !has_offset(p)) continue;
    x = p.ra_arcsec / scale;
    y = p.dec_arcsec / scale;
    if (known(p.fwhm_arcsec)) hfd = *p.fwhm_arcsec / scale;
    break;
  }
  return fmt::format(
      "Lock position = 0.000, 0.000, Star position = {:.3f}, {:.3f}, HFD = {:.2f} px", x, y, hfd);
}

void write_header(std::string& out, const GuideLogSection& s, double start) {
  const auto scale = written_scale(s.pixel_scale_arcsec_per_px);
  const bool focal = std::isfinite(s.focal_length_mm) && s.focal_length_mm > 0.0;
  const bool exposure = std::isfinite(s.exposure_s) && s.exposure_s >= 0.0;
  auto line = [&out](const std::string& text) { out += text + "\n"; };
  line("\nGuiding Begins at " + phd2_date_text(start));
  line("Equipment Profile = lvmagp " + one_line(s.telescope));
  line(fmt::format("Pixel scale = {}, Binning = 1, Focal length = {}",
                   scale ? fmt::format("{:.2f} arc-sec/px", *scale) : "unspecified",
                   focal ? fmt::format("{:.0f} mm", s.focal_length_mm) : "unspecified"));
  line("Exposure = " + (exposure ? fmt::format("{} ms", std::lround(s.exposure_s * 1000.0))
                                 : std::string("unspecified")));
  line(
      fmt::format("Mount = lvm.{}.pwi, connected, guiding {}, xAngle = 0.0, xRate = 1.000, "
                  "yAngle = 90.0, yRate = 1.000, parity = +/+",
                  one_line(s.telescope), s.corrections_enabled ? "enabled" : "disabled"));
  line(pointing_line(s));
  line(lock_line(s, scale.value_or(1.0)));
  line(
      "Frame,Time,mount,dx,dy,RARawDistance,DECRawDistance,RAGuideDistance,DECGuideDistance,"
      "RADuration,RADirection,DECDuration,DECDirection,XStep,YStep,StarMass,SNR,ErrorCode");
}

double finite_or_zero(const std::optional<double>& v) {
  return known(v) ? *v : 0.0;
}

// Writes one section's rows, INFO lines and end, in point order.
class SectionWriter {
 public:
  SectionWriter(std::string& out, const GuideLogSection& s, const Phd2LogOptions& o, double start)
      : out_(out),
        options_(o),
        start_(start),
        scale_(written_scale(s.pixel_scale_arcsec_per_px).value_or(1.0)) {
    for (const GuideLogNote& n : s.notes)
      if (std::isfinite(n.t_unix_s)) notes_.push_back(n);
    std::stable_sort(notes_.begin(), notes_.end(),
                     [](const auto& a, const auto& b) { return a.t_unix_s < b.t_unix_s; });
  }

  void point(const GuidePoint& p) {
    if (!std::isfinite(p.t)) return;
    if (p.mode == "acquisition" && guiding_) {
      if (acquisition_frames_++ == 0) {
        notes_until(p.t);
        info(fmt::format("lvmagp re-acquisition at frame {} (acquisition mode)", p.frameno));
      }
      return;
    }
    if (p.mode != "guide") return;
    notes_until(p.t);
    if (acquisition_frames_ > 0)
      info(fmt::format("lvmagp guiding resumed at frame {} after {} acquisition frames", p.frameno,
                       acquisition_frames_));
    acquisition_frames_ = 0;
    guiding_ = true;
    ++rows_;
    has_offset(p) ? guide_row(p) : drop_row(p);
  }

  void finish(double end) {
    notes_until(std::numeric_limits<double>::infinity());
    out_ += "Guiding Ends at " + phd2_date_text(end) + "\n";
  }

 private:
  void info(const std::string& text) { out_ += "INFO: " + one_line(text) + "\n"; }

  void notes_until(double t) {
    for (; next_note_ < notes_.size() && notes_[next_note_].t_unix_s <= t; ++next_note_)
      info(notes_[next_note_].text);
  }

  std::int64_t frame(const GuidePoint& p) const { return p.frameno >= 1 ? p.frameno : rows_; }

  void guide_row(const GuidePoint& p) {
    const double ra = p.ra_arcsec / scale_, dec = p.dec_arcsec / scale_;
    const double guide_ra = finite_or_zero(p.corr_ra_arcsec) / scale_;
    const double guide_dec = finite_or_zero(p.corr_dec_arcsec) / scale_;
    fmt::format_to(
        std::back_inserter(out_),
        "{},{:.3f},\"Mount\",{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},{:.3f},0,,0,,,,{},0.00,0\n",
        frame(p), p.t - start_, ra, dec, ra, dec, guide_ra, guide_dec,
        std::max<std::int64_t>(p.n_sources, 0));
  }

  // PHD2's FrameDropped row: "%d,%.3f,"DROP",,,,,,,,,,,,,%.f,%.2f,%d,"%s"".
  void drop_row(const GuidePoint& p) {
    fmt::format_to(std::back_inserter(out_), "{},{:.3f},\"DROP\",,,,,,,,,,,,,{},0.00,{},\"{}\"\n",
                   frame(p), p.t - start_, std::max<std::int64_t>(p.n_sources, 0),
                   options_.drop_error_code, drop_field(options_.drop_text));
  }

  std::string& out_;
  const Phd2LogOptions& options_;
  double start_;
  double scale_;
  std::vector<GuideLogNote> notes_;
  std::size_t next_note_ = 0;
  bool guiding_ = false;
  int acquisition_frames_ = 0;
  std::int64_t rows_ = 0;
};

// The mount's last reported position (lvmpwi's keywords as the view names them).
void set_pointing(const TelescopeView& telescope, GuideLogSection& section) {
  auto mount = telescope.devices.find("mount");
  if (mount == telescope.devices.end()) return;
  auto value = [&](const char* key) -> std::optional<double> {
    auto it = mount->second.values.find(key);
    return it == mount->second.values.end() ? std::nullopt : std::optional<double>(it->second);
  };
  section.ra_h = value("ra_h");
  section.dec_deg = value("dec_deg");
  section.alt_deg = value("alt_deg");
  section.az_deg = value("az_deg");
}

}  // namespace

std::string phd2_date_text(double unix_s) {
  using namespace std::chrono;
  if (!std::isfinite(unix_s)) return "unknown";
  const sys_seconds s{seconds{static_cast<long long>(std::floor(unix_s))}};
  const sys_days day = floor<days>(s);
  const year_month_day ymd{day};
  const hh_mm_ss hms{s - day};
  return fmt::format("{:04d}-{:02d}-{:02d} {:02d}:{:02d}:{:02d}", static_cast<int>(ymd.year()),
                     static_cast<unsigned>(ymd.month()), static_cast<unsigned>(ymd.day()),
                     hms.hours().count(), hms.minutes().count(), hms.seconds().count());
}

std::string phd2_guide_log(const std::vector<GuideLogSection>& sections,
                           const Phd2LogOptions& options) {
  double enabled = options.log_enabled_unix_s;
  for (const GuideLogSection& s : sections)
    if (auto times = section_times(s); times && !std::isfinite(enabled)) enabled = times->first;
  std::string out = "PHD2 version lvmagp " + one_line(options.lvmagp_version) +
                    ", Log version 2.5. Log enabled at " + phd2_date_text(enabled) + "\n";
  int written = 0;
  double guiding_s = 0.0, closed = enabled;
  for (const GuideLogSection& s : sections) {
    const auto times = section_times(s);
    if (!times) continue;
    write_header(out, s, times->first);
    SectionWriter writer(out, s, options, times->first);
    for (const GuidePoint& p : s.points) writer.point(p);
    writer.finish(times->second);
    ++written;
    guiding_s += times->second - times->first;
    closed = times->second;
  }
  out += fmt::format("\nLog Summary: calcnt:0 gcnt:{} gdur:{:.0f} gacnt:0\n", written, guiding_s);
  return out + "Log closed at " + phd2_date_text(closed) + "\n";
}

std::vector<GuideLogSection> guide_log_sections(const TelescopeView& telescope,
                                                const GuideRunOptions& options) {
  std::vector<GuideLogSection> runs;
  auto flush = [&](GuideLogSection& run) {
    const bool guided = std::any_of(run.points.begin(), run.points.end(),
                                    [](const GuidePoint& p) { return p.mode == "guide"; });
    if (guided) runs.push_back(std::move(run));
    run = GuideLogSection{};
  };
  GuideLogSection run;
  double last_t = kNaN;
  for (const GuidePoint& p : telescope.guide) {
    if (!std::isfinite(p.t)) continue;
    if (std::isfinite(last_t) && p.t - last_t > options.max_gap_s) flush(run);
    run.points.push_back(p);
    last_t = p.t;
  }
  flush(run);
  for (GuideLogSection& s : runs) {
    s.telescope = telescope.name;
    s.pixel_scale_arcsec_per_px = options.pixel_scale_arcsec_per_px;
    s.focal_length_mm = options.focal_length_mm;
    s.exposure_s = options.exposure_s;
  }
  if (!runs.empty()) set_pointing(telescope, runs.back());
  return runs;
}

}  // namespace lvmagp::view
