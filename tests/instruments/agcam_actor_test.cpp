// lvm.<tel>.agcam over fake cameras: expose replies and files (lvmcam layout and header
// keywords), @unique, bad input; status and list.
#include "instruments/agcam_actor.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <asio/co_spawn.hpp>

#include "fakes.hpp"
#include "image/fits.hpp"
#include "world.hpp"

namespace lvmagp::instruments::testing {
namespace {

class AgcamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = std::filesystem::temp_directory_path() /
          ("lvmagp-agcam-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
           "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir);
    east = std::make_shared<FakeCamera>("east", w.ex);
    west = std::make_shared<FakeCamera>("west", w.ex);
    transport = w.connect("lvm.sci.agcam");
    AgcamActorOptions o;
    o.name = "lvm.sci.agcam";
    o.telescope = "sci";
    o.data_dir = dir.string();
    auto a = make_agcam_actor(o, {east, west}, *transport, w.ex);
    ASSERT_TRUE(a) << a.error().message;
    actor = std::move(*a);
    w.start(*actor);
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  actor::CommandResult send(const std::string& c) {
    auto r = w.send("lvm.sci.agcam", c);
    expect_schema_valid(actor->actor().schema(), r);
    return r;
  }
  std::vector<std::string> filenames(const actor::CommandResult& r) {
    std::vector<std::string> out;
    for (const auto& x : r.replies) {
      if (x.keywords.contains("filename")) out.push_back(x.keywords["filename"]["filename"]);
    }
    return out;
  }
  World w;
  std::filesystem::path dir;
  std::shared_ptr<FakeCamera> east, west;
  std::unique_ptr<actor::Transport> transport;
  std::unique_ptr<InstrumentActor> actor;
};

TEST_F(AgcamTest, ExposeWritesLvmcamFiles) {
  auto r = send("expose -n 7 --object 2");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  const long sjd = sjd_lco(kT0);
  // 2026-03-01T04:00Z is MJD 61100.1667: SJD = floor(MJD + 0.4) = 61100.
  EXPECT_EQ(sjd, 61100);
  auto files = filenames(r);
  ASSERT_EQ(files.size(), 2u);
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files[0], (dir / "61100" / "lvm.sci.agcam.east_00000007.fits").string());
  EXPECT_EQ(files[1], (dir / "61100" / "lvm.sci.agcam.west_00000007.fits").string());
  int integrating = 0;
  for (const auto& x : r.replies) {
    if (x.keywords.contains("exposure_state") &&
        x.keywords["exposure_state"]["state"] == "integrating") {
      ++integrating;
      EXPECT_EQ(x.keywords["exposure_state"]["image_type"], "object");
      EXPECT_DOUBLE_EQ(x.keywords["exposure_state"]["exposure_time"].get<double>(), 2.0);
    }
  }
  EXPECT_EQ(integrating, 2);
  auto hdus = image::list_hdus(files[0]);
  ASSERT_TRUE(hdus) << hdus.error().message;
  ASSERT_EQ(hdus->size(), 3u);
  EXPECT_EQ((*hdus)[1].name, "RAW");
  EXPECT_EQ((*hdus)[2].name, "PROC");
  auto raw = image::read_fits_image(files[0], "RAW");
  ASSERT_TRUE(raw) << raw.error().message;
  EXPECT_TRUE(raw->compressed);
  EXPECT_EQ(raw->pixels.width(), 16);
  for (const char* k :
       {"VCAM",     "BASECAMV", "CAMNAME",  "CAMUID",   "IMAGETYP", "EXPTIME",  "EXPTIMEN",
        "STACK",    "STACKFUN", "TIMESYS",  "DATE-OBS", "OBSERVAT", "TELESCOP", "LMST",
        "INSTRUME", "GAIN",     "BINX",     "BINY",     "CAMTYPE",  "CAMTEMP",  "PIXSIZE",
        "PIXSCALE", "GENREVX",  "GENREVY",  "RA",       "DEC",      "ALT",      "AZ",
        "FIELDROT", "AIRMASS",  "PWA0POS",  "PWA0T",    "PWA1POS",  "PWA1T",    "KMIRDROT",
        "KMIRSTEP", "FOCUSDT",  "BENTEMPI", "BENHUMI",  "BENPRESI", "BENTEMPO", "BENHUMO",
        "BENPRESO"}) {
    EXPECT_TRUE(raw->header.contains(k)) << k;
  }
  EXPECT_EQ(*raw->header.get_string("CAMNAME"), "east");
  EXPECT_EQ(*raw->header.get_string("TIMESYS"), "TAI");
  // DATE-OBS in TAI: 37 s after the UTC start.
  EXPECT_EQ(*raw->header.get_string("DATE-OBS"), "2026-03-01T04:00:37.000");
  EXPECT_DOUBLE_EQ(*raw->header.get_double("RA"), 10.0);     // the driver's card is kept
  EXPECT_DOUBLE_EQ(*raw->header.get_double("ALT"), -999.0);  // unknown scraper keyword
  auto proc = image::read_fits_header(files[0], "PROC");
  ASSERT_TRUE(proc);
  for (const char* k :
       {"TELESCOP", "CAMNAME", "DARKFILE", "DIRNAME", "GUIDERV", "SOURCESF", "FWHM", "RA", "DEC",
        "PA", "ZEROPT", "ORIGFILE", "REPROC", "REFFILE", "ISFSWEEP", "SOLVED", "WCSMODE"}) {
    EXPECT_TRUE(proc->header.contains(k)) << k;
  }
  // Without -n the number is one more than the day's largest.
  r = send("expose east 1");
  files = filenames(r);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(files[0], (dir / "61100" / "lvm.sci.agcam.east_00000008.fits").string());
}

TEST_F(AgcamTest, ExposeWhileExposingFails) {
  actor::CommandResult first;
  actor::SendOptions o;
  o.time_limit_s = 60;
  asio::co_spawn(w.ex.io(), w.client().send_command("lvm.sci.agcam", "expose 5", o),
                 [&](std::exception_ptr, actor::CommandResult r) { first = std::move(r); });
  w.advance(1.0);
  auto second = w.send("lvm.sci.agcam", "expose 5");
  EXPECT_EQ(codes(second), ">f");
  EXPECT_NE(second.error_text().find("already running"), std::string::npos) << second.error_text();
  w.advance(10.0);
  ASSERT_FALSE(first.replies.empty());
  EXPECT_EQ(first.replies.back().code, actor::MessageCode::kDone);
  EXPECT_EQ(east->frames, 1u);
  EXPECT_EQ(west->frames, 1u);
}

TEST_F(AgcamTest, BadInputAndCameraFaults) {
  auto r = send("expose north 1");
  EXPECT_EQ(codes(r), ">f");
  EXPECT_NE(r.error_text().find("Unknown camera 'north'"), std::string::npos);
  r = send("expose -5");
  EXPECT_EQ(codes(r), ">f");
  r = send("expose -s 3 1");
  EXPECT_EQ(codes(r), ">f");
  EXPECT_EQ(east->frames, 0u);
  // A bias forces EXPTIME 0.
  r = send("expose east --bias 30");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone);
  EXPECT_NEAR(w.elapsed_s(), 0.5, 1e-6);  // read-out only
  west->fault = "GenICam timeout";
  r = send("expose 1");
  EXPECT_EQ(r.replies.back().code, actor::MessageCode::kFailed);
  EXPECT_EQ(r.error_text(), "One or more cameras failed to expose.");
  bool camera_error = false;
  for (const auto& x : r.replies) {
    if (x.code == actor::MessageCode::kError && x.keywords["error"].is_object()) {
      EXPECT_EQ(x.keywords["error"]["camera"], "west");
      camera_error = true;
    }
  }
  EXPECT_TRUE(camera_error);
}

TEST_F(AgcamTest, StatusAndList) {
  auto r = send("status");
  ASSERT_EQ(codes(r), ">ii:");
  EXPECT_EQ(r.replies[1].keywords["status"]["camera"], "east");
  EXPECT_EQ(r.replies[1].keywords["status"]["camera_state"], "idle");
  r = send("list");
  EXPECT_EQ(last(r)["cameras"], (actor::Json{"east", "west"}));
}

// basecam's status (actor/commands/status.py:27-39): `i` status per camera; a camera that does
// not answer fails the command with {camera, error}, so no reply lacks status.camera_state.
TEST_F(AgcamTest, StatusFailsAtACameraThatDoesNotAnswer) {
  west->status_fails = true;
  auto r = send("status");
  ASSERT_EQ(codes(r), ">if");
  EXPECT_EQ(r.replies[1].keywords["status"]["camera"], "east");
  EXPECT_EQ(r.replies[1].keywords["status"]["camera_state"], "idle");
  EXPECT_EQ(last(r)["camera"], "west");
  EXPECT_NE(last(r)["error"].get<std::string>().find("west did not answer"), std::string::npos);
  EXPECT_FALSE(last(r).contains("status"));
}

// lvmcam's reconnect (actor/commands/reconnect.py:22-70): no parameters, every camera, `e` for
// one that fails, and always `:`.
TEST_F(AgcamTest, ReconnectReportsFailuresAndFinishes) {
  auto m = send("get-command-model reconnect");
  for (const auto& p : last(m)["command_model"]["params"]) EXPECT_EQ(p["name"], "help");
  west->fault = "arv-device-error-quark: timeout";
  auto r = send("reconnect");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  std::string texts;
  for (const auto& x : r.replies) {
    if (x.keywords.contains("text"))
      texts += std::string(1, actor::to_char(x.code)) + " " +
               x.keywords["text"].get<std::string>() + "\n";
  }
  EXPECT_NE(texts.find("w reconnecting camera 'east'"), std::string::npos) << texts;
  EXPECT_NE(texts.find("i Camera east connected"), std::string::npos) << texts;
  EXPECT_NE(texts.find("e Camera west failed connecting: arv-device-error-quark: timeout"),
            std::string::npos)
      << texts;
}

// basecam's status CAMERAS: click.argument(nargs=-1, type=str, required=False).
TEST_F(AgcamTest, StatusCommandModelIsBasecams) {
  auto r = send("get-command-model status");
  actor::Json params = actor::Json::array();
  for (const auto& p : last(r)["command_model"]["params"]) {
    if (p["name"] != "help") params.push_back(p);
  }
  const actor::Json want = actor::Json::parse(R"([{"name": "cameras",
    "param_type_name": "argument", "opts": ["CAMERAS"], "secondary_opts": [],
    "type": {"param_type": "String", "name": "text"}, "required": false, "nargs": -1,
    "multiple": false, "default": null, "envvar": null}])");
  ASSERT_EQ(params.size(), 1u) << actor::dump_json(params);
  for (auto it = want[0].begin(); it != want[0].end(); ++it)
    EXPECT_EQ(params[0][it.key()], it.value()) << it.key();
}

// lvmcam numbers the frames of a night after the highest file of its directory, so a restarted
// actor goes on from there.
TEST_F(AgcamTest, FrameNumbersContinueAfterTheNightsHighestFile) {
  const std::filesystem::path night = dir / std::to_string(sjd_lco(w.clock.now()));
  std::filesystem::create_directories(night);
  std::FILE* f = std::fopen((night / "lvm.sci.agcam.west_00000041.fits").c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fclose(f);
  auto r = send("expose 1");
  ASSERT_EQ(r.replies.back().code, actor::MessageCode::kDone) << r.error_text();
  auto files = filenames(r);
  ASSERT_EQ(files.size(), 2u);
  for (const auto& name : files) {
    EXPECT_NE(name.find("_00000042.fits"), std::string::npos) << name;
    EXPECT_TRUE(std::filesystem::exists(name)) << name;
  }
}

TEST(AgcamOptions, FramesAreAlwaysWrittenToLvmcamsDirectoryByDefault) {
  AgcamActorOptions o;
  o.name = "lvm.sci.agcam";
  o.telescope = "sci";
  EXPECT_EQ(o.data_dir, "/data/agcam");  // lvmcam etc/lvm.sci.agcam.yml dirname
  EXPECT_TRUE(o.validate());
  o.data_dir = "";
  auto st = o.validate();
  ASSERT_FALSE(st);
  EXPECT_NE(st.error().message.find("data_dir is empty"), std::string::npos);
}

// A data directory that cannot be written (no /data on a laptop): the frames go to
// $XDG_DATA_HOME/lvmagp/agcam, with a warning naming both.
TEST(AgcamOptions, UnwritableDataDirFallsBackWithAWarning) {
  const std::filesystem::path xdg =
      std::filesystem::temp_directory_path() / ("lvmagp-xdg-" + std::to_string(::getpid()));
  std::filesystem::remove_all(xdg);
  const char* old = std::getenv("XDG_DATA_HOME");
  const std::string saved = old != nullptr ? old : "";
  ::setenv("XDG_DATA_HOME", xdg.c_str(), 1);
  std::string warning;
  auto root = agcam_frame_root("/proc/lvmagp-agcam", &warning);
  if (old != nullptr) {
    ::setenv("XDG_DATA_HOME", saved.c_str(), 1);
  } else {
    ::unsetenv("XDG_DATA_HOME");
  }
  ASSERT_TRUE(root) << root.error().message;
  EXPECT_EQ(*root, (xdg / "lvmagp" / "agcam").string());
  EXPECT_NE(warning.find("/proc/lvmagp-agcam is not writable"), std::string::npos) << warning;
  EXPECT_NE(warning.find(*root), std::string::npos) << warning;
  // A writable directory is used as it is, silently.
  std::string none;
  auto same = agcam_frame_root(xdg.string(), &none);
  ASSERT_TRUE(same);
  EXPECT_EQ(*same, xdg.string());
  EXPECT_EQ(none, "");
  std::filesystem::remove_all(xdg);
}

}  // namespace
}  // namespace lvmagp::instruments::testing
