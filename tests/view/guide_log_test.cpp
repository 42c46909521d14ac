// Tests view/guide_log.hpp against a reader written here from PHD2 Log Viewer's rules
// (agalasso/phdlogview, logparser.cpp: LogParser::Parse and ParseEntry), and one row against a
// hand-written line in PHD2's format (OpenPHDGuiding/phd2, src/guidinglog.cpp: GuideStep).
#include "view/guide_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

namespace lvmagp::view {
namespace {

// ---- a PHD2 guide log reader, after phdlogview ----

struct Entry {
  long frame = 0;
  double dt = 0.0;
  std::string mount;
  double dx = 0, dy = 0, raraw = 0, decraw = 0, raguide = 0, decguide = 0;
  long radur = 0, decdur = 0, mass = 0, err = 0;
  double snr = 0.0;
  std::string info;
  bool found = false;  // phdlogview's StarWasFound: error code 0 (OK) or 1 (saturated)
};

struct Session {
  std::string date;
  double pixel_scale = 1.0;  // phdlogview's default when the header gives none
  bool mount_enabled = false;
  double dec_deg = 0.0;
  std::vector<Entry> entries;
  std::vector<std::string> infos;
};

struct Log {
  std::string version;
  std::vector<Session> sessions;
  std::vector<std::string> bad_rows;  // rows starting 1-9 that ParseEntry rejects
};

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

// Stricter than phdlogview's strtod/strtol (which accept any parsable prefix): the whole field.
bool to_double(const std::string& s, double* d) {
  char* end = nullptr;
  *d = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0';
}
bool to_long(const std::string& s, long* l) {
  char* end = nullptr;
  *l = std::strtol(s.c_str(), &end, 10);
  return !s.empty() && *end == '\0';
}

// An empty field is 0, as in ParseEntry; anything else must be a number.
bool optional_double(const std::string& s, double* d) {
  *d = 0.0;
  return s.empty() || to_double(s, d);
}
bool optional_long(const std::string& s, long* l) {
  *l = 0;
  return s.empty() || to_long(s, l);
}

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  fields.resize(std::max<std::size_t>(fields.size(), 19));  // missing trailing fields are empty
  return fields;
}

// ParseEntry: Frame,Time,mount,dx,dy,RARaw,DECRaw,RAGuide,DECGuide,RADur,RADir,DECDur,DECDir,
// XStep,YStep,StarMass,SNR,ErrorCode[,"info"].
bool parse_entry(const std::string& line, Entry* e) {
  const auto f = split_commas(line);
  if (!to_long(f[0], &e->frame) || !to_double(f[1], &e->dt)) return false;
  e->mount = f[2];
  double* doubles[] = {&e->dx, &e->dy, &e->raraw, &e->decraw, &e->raguide, &e->decguide};
  for (int i = 0; i < 6; ++i)
    if (!optional_double(f[3 + i], doubles[i])) return false;
  if (!optional_long(f[9], &e->radur) || !optional_long(f[11], &e->decdur)) return false;
  if (!f[10].empty() && f[10] != "E" && f[10] != "W") return false;
  if (!f[12].empty() && f[12] != "N" && f[12] != "S") return false;
  long step = 0;
  if (!optional_long(f[13], &step) || !optional_long(f[14], &step)) return false;
  if (!optional_long(f[15], &e->mass) || !optional_double(f[16], &e->snr) ||
      !optional_long(f[17], &e->err))
    return false;
  if (f[18].size() >= 2) e->info = f[18].substr(1, f[18].size() - 2);  // chop quotes
  e->found = e->err == 0 || e->err == 1;
  return true;
}

double number_after(const std::string& line, const std::string& key, double fallback) {
  const auto pos = line.find(key);
  if (pos == std::string::npos) return fallback;
  char* end = nullptr;
  const std::string rest = line.substr(pos + key.size());
  const double d = std::strtod(rest.c_str(), &end);
  return end == rest.c_str() ? fallback : d;
}

void header_line(const std::string& line, Session* s) {
  if (starts_with(line, "Mount = "))
    s->mount_enabled = line.find(", guiding enabled, ") != std::string::npos;
  else if (starts_with(line, "Pixel scale = "))
    s->pixel_scale = number_after(line, "Pixel scale = ", 1.0);
  else if (starts_with(line, "RA = "))
    s->dec_deg = number_after(line, " hr, Dec = ", 0.0);
}

// LogParser::Parse's states SKIP, GUIDING_HDR and GUIDING (no calibration sections here).
Log parse_log(const std::string& text) {
  enum class State { kSkip, kHeader, kGuiding } state = State::kSkip;
  Log log;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    line.erase(line.find_last_not_of(" \t\r\n") + 1);
    if (state == State::kSkip) {
      if (starts_with(line, "Guiding Begins at ")) {
        log.sessions.push_back({});
        log.sessions.back().date = line.substr(18);
        state = State::kHeader;
      } else if (starts_with(line, "PHD2 version ")) {
        log.version = line.substr(13, line.find(", Log version ") - 13);
      }
    } else if (state == State::kHeader) {
      if (starts_with(line, "Frame,Time,mount"))
        state = State::kGuiding;
      else
        header_line(line, &log.sessions.back());
    } else if (line.empty() || starts_with(line, "Guiding Ends")) {
      state = State::kSkip;
    } else if (line[0] >= '1' && line[0] <= '9') {
      Entry e;
      if (parse_entry(line, &e))
        log.sessions.back().entries.push_back(e);
      else
        log.bad_rows.push_back(line);
    } else if (starts_with(line, "INFO: ")) {
      log.sessions.back().infos.push_back(line.substr(6));
    }
  }
  return log;
}

// ---- inputs ----

constexpr double kStart = 1772330400.0;  // 2026-03-01 02:00:00 UTC (Python calendar.timegm)

GuidePoint guide_point(std::int64_t frameno, double t, double ra, double dec) {
  GuidePoint p;
  p.frameno = frameno;
  p.t = t;
  p.measured = true;
  p.mode = "guide";
  p.ra_arcsec = ra;
  p.dec_arcsec = dec;
  p.n_sources = 12;
  return p;
}

GuideLogSection sci_section() {
  GuideLogSection s;
  s.telescope = "sci";
  s.start_unix_s = kStart;
  s.pixel_scale_arcsec_per_px = 1.01;
  s.ra_h = 5.5;
  s.dec_deg = -30.26;
  for (int i = 0; i < 5; ++i) {
    GuidePoint p = guide_point(100 + i, kStart + 10.0 * (i + 1), 0.5 - 0.2 * i, -0.3 + 0.1 * i);
    p.corr_ra_arcsec = 0.6 * p.ra_arcsec;
    p.corr_dec_arcsec = 0.6 * p.dec_arcsec;
    s.points.push_back(p);
  }
  GuidePoint lost = guide_point(105, kStart + 60.0, 0.0, 0.0);
  lost.measured = false;
  s.points.push_back(lost);
  return s;
}

// ---- tests ----

TEST(Phd2GuideLog, FirstLineNamesLvmagpAndLogVersion25) {
  Phd2LogOptions options;
  options.lvmagp_version = "1.2.3";
  const std::string log = phd2_guide_log({sci_section()}, options);
  EXPECT_EQ(log.substr(0, log.find('\n')),
            "PHD2 version lvmagp 1.2.3, Log version 2.5. Log enabled at 2026-03-01 02:00:00");
  EXPECT_EQ(parse_log(log).version, "lvmagp 1.2.3");
}

TEST(Phd2GuideLog, ViewerReadsOneRowPerGuideFrameWithDistancesInPixels) {
  const GuideLogSection section = sci_section();
  const Log log = parse_log(phd2_guide_log({section}));
  EXPECT_TRUE(log.bad_rows.empty()) << log.bad_rows.front();
  ASSERT_EQ(log.sessions.size(), 1u);
  const Session& s = log.sessions[0];
  EXPECT_EQ(s.date, "2026-03-01 02:00:00");
  EXPECT_DOUBLE_EQ(s.pixel_scale, 1.01);
  EXPECT_TRUE(s.mount_enabled);
  EXPECT_DOUBLE_EQ(s.dec_deg, -30.3);  // %.1f, as PHD2 writes it
  ASSERT_EQ(s.entries.size(), 6u);
  // Distances are written with 3 decimals: half a unit of the last place.
  constexpr double kTolerancePx = 0.0005;
  for (std::size_t i = 0; i < 5; ++i) {
    const Entry& e = s.entries[i];
    const GuidePoint& p = section.points[i];
    SCOPED_TRACE(i);
    EXPECT_EQ(e.frame, p.frameno);
    EXPECT_EQ(e.mount, "\"Mount\"");
    EXPECT_TRUE(e.found);
    EXPECT_NEAR(e.dt, p.t - kStart, 0.0005);
    // Raw distance: the star's displacement from the lock position = +radec_offset / scale.
    EXPECT_NEAR(e.raraw, p.ra_arcsec / 1.01, kTolerancePx);
    EXPECT_NEAR(e.decraw, p.dec_arcsec / 1.01, kTolerancePx);
    EXPECT_NEAR(e.dx, e.raraw, 1e-12);  // xAngle 0, yAngle 90: camera axes are the mount's
    EXPECT_NEAR(e.dy, e.decraw, 1e-12);
    // Guide distance: the correction, with the sign of the error it removes.
    EXPECT_NEAR(e.raguide, *p.corr_ra_arcsec / 1.01, kTolerancePx);
    EXPECT_NEAR(e.decguide, *p.corr_dec_arcsec / 1.01, kTolerancePx);
    EXPECT_EQ(e.radur, 0);
    EXPECT_EQ(e.decdur, 0);
    EXPECT_EQ(e.mass, 12);
  }
  EXPECT_GT(s.entries[0].raraw, 0.0);  // +0.5" east stays positive
  EXPECT_LT(s.entries[0].decraw, 0.0);
  for (std::size_t i = 1; i < s.entries.size(); ++i)
    EXPECT_GT(s.entries[i].dt, s.entries[i - 1].dt);
}

// lvmagp's loop: the mount moves by the correction, so the next error is this one minus the
// correction plus drift. phdlogview's drift analysis (AnalysisWin.cpp) undoes corrections as
// raw[n] - raw[n-1] + guide[n-1] = drift: it must recover lvmagp's drift.
TEST(Phd2GuideLog, CorrectionsUndoTheWayPhdLogViewAssumes) {
  GuideLogSection s;
  s.telescope = "sci";
  s.start_unix_s = kStart;
  s.pixel_scale_arcsec_per_px = 0.5;
  const double drift_ra = 0.12, drift_dec = -0.08;  // arcsec per frame
  double ra = 1.0, dec = -0.6;
  for (int i = 0; i < 8; ++i) {
    GuidePoint p = guide_point(i + 1, kStart + 10.0 * i, ra, dec);
    p.corr_ra_arcsec = 0.7 * ra;  // PID output on target - measured: the error's sign
    p.corr_dec_arcsec = 0.7 * dec;
    s.points.push_back(p);
    ra += drift_ra - *p.corr_ra_arcsec;
    dec += drift_dec - *p.corr_dec_arcsec;
  }
  const Log log = parse_log(phd2_guide_log({s}));
  ASSERT_EQ(log.sessions.size(), 1u);
  const auto& e = log.sessions[0].entries;
  ASSERT_EQ(e.size(), 8u);
  for (std::size_t i = 1; i < e.size(); ++i) {
    // Three rounded values of 0.0005 px each, at 0.5"/px.
    EXPECT_NEAR((e[i].raraw - e[i - 1].raraw + e[i - 1].raguide) * 0.5, drift_ra, 0.00075);
    EXPECT_NEAR((e[i].decraw - e[i - 1].decraw + e[i - 1].decguide) * 0.5, drift_dec, 0.00075);
  }
}

TEST(Phd2GuideLog, UnmeasuredFrameIsADroppedFrameTheViewerCountsAsLost) {
  const Log log = parse_log(phd2_guide_log({sci_section()}));
  ASSERT_EQ(log.sessions.size(), 1u);
  ASSERT_EQ(log.sessions[0].entries.size(), 6u);
  const Entry& drop = log.sessions[0].entries.back();
  EXPECT_EQ(drop.frame, 105);
  EXPECT_EQ(drop.mount, "\"DROP\"");
  EXPECT_FALSE(drop.found);
  EXPECT_EQ(drop.err, 8);  // PHD2's STAR_ERROR
  EXPECT_EQ(drop.info, "lvmagp: not measured");
  EXPECT_NEAR(drop.dt, 60.0, 1e-9);
}

TEST(Phd2GuideLog, TwoGuideRunsOfAViewAreTwoSections) {
  TelescopeView t;
  t.name = "spec";
  GuidePoint acquiring = guide_point(1, kStart, 30.0, -20.0);
  acquiring.mode = "acquisition";
  t.guide.push_back(acquiring);  // the guide command's own acquisition: not a row
  for (int i = 0; i < 4; ++i)
    t.guide.push_back(guide_point(2 + i, kStart + 10.0 * (i + 1), 0.1, 0.1));
  for (int i = 0; i < 3; ++i)  // 20 min later
    t.guide.push_back(guide_point(50 + i, kStart + 1200.0 + 10.0 * i, -0.1, 0.2));
  t.devices["mount"].values = {
      {"ra_h", 12.0}, {"dec_deg", -60.0}, {"alt_deg", 50.0}, {"az_deg", 170.0}};
  const auto sections = guide_log_sections(t);
  ASSERT_EQ(sections.size(), 2u);
  EXPECT_FALSE(sections[0].dec_deg.has_value());  // the mount's position is the latest run's
  ASSERT_TRUE(sections[1].dec_deg.has_value());
  const std::string text = phd2_guide_log(sections);
  const Log log = parse_log(text);
  ASSERT_EQ(log.sessions.size(), 2u);
  EXPECT_EQ(log.sessions[0].entries.size(), 4u);
  EXPECT_EQ(log.sessions[1].entries.size(), 3u);
  EXPECT_EQ(log.sessions[0].date, "2026-03-01 02:00:10");  // the first guide frame
  EXPECT_EQ(log.sessions[1].date, "2026-03-01 02:20:00");
  EXPECT_EQ(log.sessions[1].entries[0].frame, 50);
  EXPECT_NEAR(log.sessions[1].entries[0].dt, 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(log.sessions[1].dec_deg, -60.0);
  EXPECT_NE(text.find("Equipment Profile = lvmagp spec\n"), std::string::npos);
  EXPECT_NE(text.find("Mount = lvm.spec.pwi, connected, guiding enabled, "), std::string::npos);
  EXPECT_NE(text.find("RA/Dec = Unknown, Hour angle = Unknown, Pier side = N/A, Rotator pos = "
                      "N/A, Alt = Unknown, Az = Unknown\n"),
            std::string::npos);
  EXPECT_NE(text.find("Alt = 50.0 deg, Az = 170.0 deg\n"), std::string::npos);
  EXPECT_NE(text.find("\nLog Summary: calcnt:0 gcnt:2 gdur:50 gacnt:0\n"), std::string::npos);
  EXPECT_EQ(text.substr(text.rfind("Log closed")), "Log closed at 2026-03-01 02:20:20\n");
}

TEST(Phd2GuideLog, ReacquisitionAndNotesAreInfoLinesBeforeTheNextRow) {
  GuideLogSection s = sci_section();
  s.points.resize(3);
  GuidePoint reacquiring = guide_point(103, kStart + 40.0, 9.0, 9.0);
  reacquiring.mode = "acquisition";
  s.points.push_back(reacquiring);
  reacquiring.t += 10.0;
  reacquiring.frameno = 104;
  s.points.push_back(reacquiring);
  s.points.push_back(guide_point(105, kStart + 60.0, 0.1, 0.1));
  s.notes.push_back({kStart + 15.0, "dither by 1.0\"\nsecond line"});
  s.notes.push_back({std::nan(""), "never written"});
  const std::string text = phd2_guide_log({s});
  const Log log = parse_log(text);
  ASSERT_EQ(log.sessions.size(), 1u);
  const Session& session = log.sessions[0];
  EXPECT_EQ(session.entries.size(), 4u);  // the two acquisition frames are not rows
  ASSERT_EQ(session.infos.size(), 3u);
  EXPECT_EQ(session.infos[0], "dither by 1.0\" second line");
  EXPECT_EQ(session.infos[1], "lvmagp re-acquisition at frame 103 (acquisition mode)");
  EXPECT_EQ(session.infos[2], "lvmagp guiding resumed at frame 105 after 2 acquisition frames");
  // The note (at 15 s) lies between the rows at 10 s and 20 s.
  EXPECT_LT(text.find("\n100,"), text.find("INFO: dither"));
  EXPECT_GT(text.find("\n101,"), text.find("INFO: dither"));
  EXPECT_EQ(text.find("never written"), std::string::npos);
}

TEST(Phd2GuideLog, GoldenSectionInPhd2sFormat) {
  GuideLogSection s;
  s.telescope = "skye";
  s.start_unix_s = 1709251199.0;  // 2024-02-29 23:59:59 UTC (calendar.timegm)
  s.end_unix_s = s.start_unix_s + 30.0;
  s.pixel_scale_arcsec_per_px = 2.0;
  s.focal_length_mm = 1839.8;
  s.exposure_s = 5.0;
  s.ra_h = 14.25;
  s.dec_deg = -45.0;
  s.ha_h = -1.5;
  s.alt_deg = 60.04;
  s.az_deg = 120.0;
  GuidePoint p = guide_point(7, s.start_unix_s + 5.25, 1.5, -0.25);
  p.corr_ra_arcsec = 1.0;
  p.corr_dec_arcsec = -0.5;
  p.n_sources = 42;
  p.fwhm_arcsec = 3.0;
  s.points.push_back(p);
  Phd2LogOptions options;
  options.lvmagp_version = "0.1.0";
  const std::string want =
      "PHD2 version lvmagp 0.1.0, Log version 2.5. Log enabled at 2024-02-29 23:59:59\n"
      "\n"
      "Guiding Begins at 2024-02-29 23:59:59\n"
      "Equipment Profile = lvmagp skye\n"
      "Pixel scale = 2.00 arc-sec/px, Binning = 1, Focal length = 1840 mm\n"
      "Exposure = 5000 ms\n"
      "Mount = lvm.skye.pwi, connected, guiding enabled, xAngle = 0.0, xRate = 1.000, "
      "yAngle = 90.0, yRate = 1.000, parity = +/+\n"
      "RA = 14.25 hr, Dec = -45.0 deg, Hour angle = -1.50 hr, Pier side = N/A, Rotator pos = N/A, "
      "Alt = 60.0 deg, Az = 120.0 deg\n"
      "Lock position = 0.000, 0.000, Star position = 0.750, -0.125, HFD = 1.50 px\n"
      "Frame,Time,mount,dx,dy,RARawDistance,DECRawDistance,RAGuideDistance,DECGuideDistance,"
      "RADuration,RADirection,DECDuration,DECDirection,XStep,YStep,StarMass,SNR,ErrorCode\n"
      "7,5.250,\"Mount\",0.750,-0.125,0.750,-0.125,0.500,-0.250,0,,0,,,,42,0.00,0\n"
      "Guiding Ends at 2024-03-01 00:00:29\n"
      "\n"
      "Log Summary: calcnt:0 gcnt:1 gdur:30 gacnt:0\n"
      "Log closed at 2024-03-01 00:00:29\n";
  EXPECT_EQ(phd2_guide_log({s}, options), want);
}

TEST(Phd2GuideLog, DropRowMatchesPhd2sFrameDroppedFormat) {
  GuideLogSection s = sci_section();
  s.points = {s.points.back()};
  s.points[0].n_sources = 3;
  Phd2LogOptions options;
  options.drop_text = "no \"solution\", 2 cameras";
  const std::string text = phd2_guide_log({s}, options);
  // PHD2: "%d,%.3f,"DROP",,,,,,,,,,,,,%.f,%.2f,%d,"%s"", the text without commas or quotes.
  EXPECT_NE(text.find("\n105,60.000,\"DROP\",,,,,,,,,,,,,3,0.00,8,\"no 'solution'; 2 cameras\"\n"),
            std::string::npos)
      << text;
}

TEST(Phd2GuideLog, UnspecifiedScaleKeepsArcsecAndNonFiniteValuesAreSkipped) {
  GuideLogSection s = sci_section();
  s.pixel_scale_arcsec_per_px = std::nan("");
  s.focal_length_mm = 0.0;
  s.points[1].t = std::nan("");          // not a row
  s.points[2].ra_arcsec = std::nan("");  // a dropped frame
  const std::string text = phd2_guide_log({s});
  EXPECT_NE(text.find("Pixel scale = unspecified, Binning = 1, Focal length = unspecified\n"),
            std::string::npos);
  const Log log = parse_log(text);
  ASSERT_EQ(log.sessions.size(), 1u);
  const Session& session = log.sessions[0];
  EXPECT_DOUBLE_EQ(session.pixel_scale, 1.0);
  ASSERT_EQ(session.entries.size(), 5u);
  EXPECT_NEAR(session.entries[0].raraw, 0.5, 1e-9);  // arcsec, the viewer's scale 1.0
  EXPECT_EQ(session.entries[1].frame, 102);
  EXPECT_FALSE(session.entries[1].found);
}

TEST(Phd2GuideLog, SectionWithoutStartIsLeftOutAndRowsNeverExceedTheViewersBuffer) {
  GuideLogSection empty;
  empty.telescope = "skyw";
  GuideLogSection s = sci_section();
  Phd2LogOptions options;
  options.drop_text = std::string(400, 'x');
  const Log log = parse_log(phd2_guide_log({empty, s}, options));
  ASSERT_EQ(log.sessions.size(), 1u);
  const std::string text = phd2_guide_log({s}, options);
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] >= '1' && line[0] <= '9') {
      EXPECT_LT(line.size(), 253u) << line;
    }
}

TEST(Phd2GuideLog, DateTextIsUtc) {
  EXPECT_EQ(phd2_date_text(0.0), "1970-01-01 00:00:00");
  EXPECT_EQ(phd2_date_text(1709251199.9), "2024-02-29 23:59:59");
  EXPECT_EQ(phd2_date_text(std::nan("")), "unknown");
}

}  // namespace
}  // namespace lvmagp::view
