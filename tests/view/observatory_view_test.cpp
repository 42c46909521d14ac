// view::ObservatoryView folding replies shaped as lvmagp's actors send them (lvmguider's,
// lvmcam's, lvmpwi's and lvmtan's keywords): guide points with their frame counts and
// corrections, a second focus command replacing the first's curve, lvmcam files naming the
// camera and frame, device positions per telescope, bounded guide history and log, malformed
// keywords counted, other actors ignored.
#include "view/observatory_view.hpp"

#include <gtest/gtest.h>

namespace lvmagp::view {
namespace {

using actor::Json;

actor::Reply reply(const std::string& sender, Json keywords,
                   actor::MessageCode code = actor::MessageCode::kInfo, std::int64_t t = 100) {
  actor::Reply r;
  r.sender = sender;
  r.code = code;
  r.keywords = std::move(keywords);
  r.timestamp_s = t;
  return r;
}

Json pointing(int frameno, double ra, double dec, bool measured = true) {
  return {{"measured_pointing",
           {{"frameno", frameno},
            {"radec_offset", {ra, dec}},
            {"pa_offset", 0.02},
            {"mode", "guide"},
            {"measured", measured}}}};
}

TEST(ObservatoryView, AGuideFrameFoldsItsCountsPointingAndCorrection) {
  ObservatoryView v;
  v.ingest(reply("lvm.skyw.guider", {{"status", "0x4"}, {"status_labels", "GUIDING,EXPOSING"}},
                 actor::MessageCode::kDebug));
  EXPECT_EQ(
      v.ingest(reply(
          "lvm.skyw.guider",
          {{"frame",
            {{"seqno", 7}, {"filenames", Json::array()}, {"n_sources", 33}, {"fwhm", 1.6}}}})),
      "skyw");
  v.ingest(reply("lvm.skyw.guider", pointing(7, 0.3, -0.4), actor::MessageCode::kInfo, 105));
  v.ingest(reply("lvm.skyw.guider",
                 {{"correction_applied",
                   {{"frameno", 7}, {"radec_applied", {0.2, -0.3}}, {"rot_applied", 0.01}}}}));
  const TelescopeView* t = v.telescope("skyw");
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->guide.size(), 1u);
  const GuidePoint& p = t->guide[0];
  EXPECT_EQ(p.frameno, 7);
  EXPECT_DOUBLE_EQ(p.t, 105.0);
  EXPECT_TRUE(p.measured);
  EXPECT_DOUBLE_EQ(p.ra_arcsec, 0.3);
  EXPECT_DOUBLE_EQ(p.dec_arcsec, -0.4);
  EXPECT_DOUBLE_EQ(p.pa_deg, 0.02);
  EXPECT_EQ(p.n_sources, 33);
  ASSERT_TRUE(p.fwhm_arcsec);
  EXPECT_DOUBLE_EQ(*p.fwhm_arcsec, 1.6);
  ASSERT_TRUE(p.corr_ra_arcsec && p.corr_pa_deg);
  EXPECT_DOUBLE_EQ(*p.corr_ra_arcsec, 0.2);
  EXPECT_DOUBLE_EQ(*p.corr_pa_deg, 0.01);
  EXPECT_EQ(t->activity, "guide");
}

TEST(ObservatoryView, ASecondFocusCommandReplacesTheFirstsPointsAndCurve) {
  ObservatoryView v;
  const std::string g = "lvm.sci.guider";
  for (double x : {39.0, 40.0, 41.0})
    v.ingest(reply(g, {{"focus_point", {{"focus", x}, {"fwhm", 2.0}, {"fwhm_error", 0.1}}}}));
  v.ingest(reply(g, {{"focus_curve", {{"points", {{39.0, 2.1}, {40.0, 1.5}, {41.0, 2.2}}}}}}));
  v.ingest(reply(g,
                 {{"best_focus",
                   {{"focus", 40.05}, {"fwhm", 1.5}, {"r2", 0.99}, {"fit_method", "hyperbola"}}}},
                 actor::MessageCode::kDone));
  const TelescopeView* t = v.telescope("sci");
  ASSERT_TRUE(t && t->focus_fit);
  EXPECT_EQ(t->focus_points.size(), 3u);
  EXPECT_EQ(t->focus_fit->curve.size(), 3u);
  EXPECT_DOUBLE_EQ(t->focus_fit->focus_dt, 40.05);
  EXPECT_EQ(t->focus_fit->method, "hyperbola");
  EXPECT_TRUE(t->activity.empty());
  v.ingest(reply(g, {{"focus_point", {{"focus", 38.0}, {"fwhm", 3.0}}}}));
  EXPECT_EQ(t->focus_points.size(), 1u);
  EXPECT_FALSE(t->focus_fit);
  EXPECT_EQ(t->activity, "focus");
}

TEST(ObservatoryView, LvmcamFilesAndDeviceStatusLandOnTheirTelescope) {
  ObservatoryView v;
  v.ingest(reply("lvm.sci.agcam",
                 {{"filename",
                   {{"camera", "west"},
                    {"filename", "/data/agcam/61387/lvm.sci.agcam.west_00000042.fits"}}}}));
  v.ingest(reply("lvm.sci.agcam", {{"text", "exposing camera 'west'"}}));
  v.ingest(reply("lvm.sci.foc", {{"Position", 38.5}, {"Moving", false}}));
  v.ingest(reply("lvm.spec.fibsel", {{"Position", 1200.0}, {"NamedPosition", "P1-1"}}));
  v.ingest(reply("lvm.sci.km", {{"Position", -12.0}, {"SkyPA", 0.5}}));
  const TelescopeView* sci = v.telescope("sci");
  ASSERT_NE(sci, nullptr);
  const CameraFrame& west = sci->frames.at("west");
  EXPECT_EQ(west.frameno, 42);
  EXPECT_EQ(west.camera, "west");
  EXPECT_DOUBLE_EQ(sci->devices.at("focuser").values.at("position_dt"), 38.5);
  EXPECT_EQ(sci->devices.at("focuser").labels.at("moving"), "false");
  EXPECT_DOUBLE_EQ(sci->devices.at("kmirror").values.at("sky_pa_deg"), 0.5);
  const TelescopeView* spec = v.telescope("spec");
  ASSERT_NE(spec, nullptr);
  EXPECT_EQ(spec->devices.at("fibsel").labels.at("named"), "P1-1");
  EXPECT_TRUE(v.events().empty());  // lvmcam's per-frame chatter is not an event
}

TEST(ObservatoryView, HistoryAndLogAreBoundedAndBadKeywordsCounted) {
  ObservatoryView v(ViewOptions{5, 3});
  for (int i = 1; i <= 12; ++i) v.ingest(reply("lvm.sci.guider", pointing(i, i, 0.0)));
  const TelescopeView* t = v.telescope("sci");
  ASSERT_EQ(t->guide.size(), 5u);
  EXPECT_EQ(t->guide.front().frameno, 8);
  for (int i = 0; i < 4; ++i)
    v.ingest(
        reply("lvm.sci.guider", {{"text", "w" + std::to_string(i)}}, actor::MessageCode::kWarning));
  ASSERT_EQ(v.events().size(), 3u);
  EXPECT_EQ(v.events().front().text, "w1");
  EXPECT_EQ(v.events_total(), 4u);
  EXPECT_EQ(v.events().back().code, 'w');
  v.ingest(reply("lvm.sci.guider", {{"measured_pointing", "not an object"}}));
  v.ingest(reply("lvm.sci.guider", {{"sources", {{"xy", Json::array()}}}}));  // no camera
  // Fields of the wrong type are not a crash: they are read as absent.
  v.ingest(reply("lvm.sci.guider", {{"measured_pointing", {{"frameno", 99}, {"measured", "yes"}}},
                                    {"acquisition_step", {{"iteration", "one"}, {"solved", 1}}},
                                    {"focus_point", {{"focus", 40.0}, {"sweep", "2"}}}}));
  EXPECT_EQ(v.ignored_keywords(), 2u);
  EXPECT_FALSE(t->guide.back().measured);
  EXPECT_EQ(v.ingest(reply("gort", pointing(1, 1, 1))), "");
  EXPECT_EQ(v.ingest(reply("lvm.sci", pointing(1, 1, 1))), "");
  EXPECT_EQ(v.telescopes().size(), 1u);
  const Json j = to_json(v);
  EXPECT_EQ(j["telescopes"]["sci"]["guide"].size(), 5u);  // 9..12 and 99
  EXPECT_EQ(to_json(*t, 2)["guide"].size(), 2u);
  EXPECT_EQ(to_json(*t, 2)["guide"][0]["frameno"], 12);
  EXPECT_EQ(to_json(*t, 2)["guide"][1]["frameno"], 99);
}

// expose's frames (numbered from 1 again, never a measured_pointing) are not guide points.
TEST(ObservatoryView, FramesOutsideAGuideLoopAreNotGuidePoints) {
  ObservatoryView v(ViewOptions{4, 10});
  const std::string g = "lvm.sci.guider";
  v.ingest(reply(g, {{"status_labels", "IDLE"}}));
  for (int i = 1; i <= 10; ++i)
    v.ingest(reply(g, {{"frame", {{"seqno", i}, {"filenames", Json::array()}, {"n_sources", 5}}}}));
  EXPECT_TRUE(v.telescope("sci")->guide.empty());
  v.ingest(reply(g, {{"status_labels", "GUIDING,EXPOSING"}}));
  for (int i = 1; i <= 10; ++i)
    v.ingest(reply(g, {{"frame", {{"seqno", i}, {"filenames", Json::array()}, {"n_sources", 5}}}}));
  EXPECT_EQ(v.telescope("sci")->guide.size(), 4u);  // bounded, also without measured_pointing
}

TEST(ObservatoryView, SplitActorReadsLvmNames) {
  EXPECT_EQ(split_actor("lvm.skye.pwi"), (std::pair<std::string, std::string>{"skye", "pwi"}));
  EXPECT_FALSE(split_actor("lvmguider"));
  EXPECT_FALSE(split_actor("lvm..pwi"));
  EXPECT_FALSE(split_actor("lvm.sci."));
  EXPECT_FALSE(split_actor("lvm.s\xffi.guider"));
  EXPECT_FALSE(split_actor("lvm.sci/../x.guider"));
}

}  // namespace
}  // namespace lvmagp::view
