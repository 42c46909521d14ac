// web::WebServer on loopback, fed replies shaped as lvmguider's, lvmcam's and lvmpwi's: /api/state
// holds what they said; the frame PNG is the lvmcam file's image (a star written at a known pixel
// is bright at its binned place, the sky dark); the event stream sends a snapshot, then the
// telescope that changed; unknown telescopes, cameras and paths are 404 naming what is known; a
// client that never reads neither blocks ingest nor grows a queue; options are checked.
#include "web/server.hpp"

#include <httplib.h>
#include <netinet/in.h>
#include <png.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <arpa/inet.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>
#include <thread>

#include "actor/json.hpp"
#include "image/fits.hpp"
#include "web/frame_png.hpp"

namespace lvmagp::web::testing {
namespace {

using actor::Json;

actor::Reply reply(const std::string& sender, Json keywords, char code = 'i') {
  actor::Reply r;
  r.sender = sender;
  r.code = *actor::message_code_from_string(std::string(1, code));
  r.keywords = std::move(keywords);
  r.timestamp_s = 1'797'000'000;
  return r;
}

std::pair<std::string, int> host_port(const WebServer& s) {
  const std::string a = s.address();
  return {a.substr(0, a.rfind(':')), std::stoi(a.substr(a.rfind(':') + 1))};
}

struct Served {
  std::unique_ptr<WebServer> server;
  std::unique_ptr<httplib::Client> http;
  explicit Served(WebOptions o = {}) {
    o.listen = "127.0.0.1:0";
    auto s = WebServer::start(o);
    EXPECT_TRUE(s) << s.error().message;
    server = std::move(*s);
    auto [h, p] = host_port(*server);
    http = std::make_unique<httplib::Client>(h, p);
  }
};

// A 1600x1100 lvmcam frame: sky 1000 +- 10 ADU (deterministic), one star of 20000 ADU at (401,
// 301).
std::string write_frame(const std::filesystem::path& dir) {
  image::ImageU16 img(1600, 1100);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x)
      img.at(x, y) = static_cast<std::uint16_t>(990 + (x * 7 + y * 13) % 21);
  for (int dy = -3; dy <= 3; ++dy)
    for (int dx = -3; dx <= 3; ++dx) img.at(401 + dx, 301 + dy) = 20000;
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "lvm.sci.agcam.east_00000012.fits").string();
  EXPECT_TRUE(image::write_lvmcam_fits(path, img, {}, {}, true));
  return path;
}

void feed_guide_frame(WebServer& s, const std::string& filename) {
  s.ingest(
      reply("lvm.sci.guider", {{"status", "0x4"}, {"status_labels", "GUIDING,EXPOSING"}}, 'd'));
  s.ingest(reply("lvm.sci.guider", {{"frame",
                                     {{"seqno", 12},
                                      {"filenames", {filename}},
                                      {"flavour", "object"},
                                      {"n_sources", 40},
                                      {"fwhm", 1.4}}}}));
  s.ingest(reply("lvm.sci.guider", {{"sources",
                                     {{"frameno", 12},
                                      {"camera", "east"},
                                      {"filename", filename},
                                      {"width", 1600},
                                      {"height", 1100},
                                      {"solved", true},
                                      {"xy", {{400.0, 300.0, 5.0e5, 1}, {10.0, 20.0, 900.0, 0}}},
                                      {"ifu", nullptr}}}}));
  s.ingest(reply("lvm.sci.guider", {{"measured_pointing",
                                     {{"frameno", 12},
                                      {"radec_offset", {0.5, -0.25}},
                                      {"pa_offset", 0.01},
                                      {"mode", "guide"},
                                      {"measured", true}}}}));
  s.ingest(reply("lvm.sci.guider",
                 {{"correction_applied",
                   {{"frameno", 12}, {"radec_applied", {0.4, -0.2}}, {"rot_applied", 0.0}}}}));
  s.ingest(reply("lvm.sci.pwi", {{"altitude_degs", 61.5}, {"is_tracking", true}}));
}

TEST(WebServer, StateHoldsWhatTheRepliesSaid) {
  Served w;
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-web-server-state";
  feed_guide_frame(*w.server, write_frame(dir));
  auto res = w.http->Get("/api/state");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  const Json j = Json::parse(res->body);
  const Json& sci = j["telescopes"]["sci"];
  EXPECT_EQ(sci["status"], Json({"GUIDING", "EXPOSING"}));
  ASSERT_EQ(sci["guide"].size(), 1u);
  const Json& p = sci["guide"][0];
  EXPECT_EQ(p["frameno"], 12);
  EXPECT_DOUBLE_EQ(p["ra"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(p["dec"].get<double>(), -0.25);
  EXPECT_DOUBLE_EQ(p["corr_ra"].get<double>(), 0.4);  // the correction of the same frame
  EXPECT_EQ(p["n_sources"], 40);                      // from the frame keyword before it
  EXPECT_DOUBLE_EQ(p["fwhm"].get<double>(), 1.4);
  const Json& east = sci["frames"]["east"];
  EXPECT_EQ(east["frameno"], 12);
  ASSERT_EQ(east["sources"].size(), 2u);
  EXPECT_EQ(east["sources"][0][3], 1);
  EXPECT_EQ(east["image"], "/api/frame/sci/east.png?frameno=12");
  EXPECT_DOUBLE_EQ(sci["devices"]["mount"]["values"]["alt_deg"].get<double>(), 61.5);
  EXPECT_EQ(sci["devices"]["mount"]["labels"]["tracking"], "true");
  auto one = w.http->Get("/api/telescope/sci");
  ASSERT_TRUE(one);
  EXPECT_EQ(Json::parse(one->body)["guide"].size(), 1u);
  std::filesystem::remove_all(dir);
}

TEST(WebServer, FramePngIsTheFilesImageBinnedAndStretched) {
  Served w;
  const auto dir = std::filesystem::temp_directory_path() / "lvmagp-web-server-png";
  feed_guide_frame(*w.server, write_frame(dir));
  auto res = w.http->Get("/api/frame/sci/east.png?frameno=12");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  ASSERT_NE(png_image_begin_read_from_memory(&png, res->body.data(), res->body.size()), 0);
  png.format = PNG_FORMAT_GRAY;
  // 1600 px at most 1024 across: 2x2 blocks.
  ASSERT_EQ(png.width, 800u);
  ASSERT_EQ(png.height, 550u);
  std::vector<std::uint8_t> px(PNG_IMAGE_SIZE(png));
  ASSERT_NE(png_image_finish_read(&png, nullptr, px.data(), 0, nullptr), 0);
  // The star (0-based 400..406, 300..306) at PNG (200..203, 150..153), row 0 = FITS row 1.
  EXPECT_GT(px[151 * 800 + 201], 200);
  EXPECT_LT(px[20 * 800 + 600], 90);  // sky
  std::filesystem::remove_all(dir);
}

TEST(WebServer, UnknownThingsAre404NamingWhatIsKnown) {
  Served w;
  feed_guide_frame(*w.server, "/nonexistent/lvm.sci.agcam.east_00000012.fits");
  auto tel = w.http->Get("/api/telescope/skyx");
  ASSERT_TRUE(tel);
  EXPECT_EQ(tel->status, 404);
  EXPECT_NE(tel->body.find("known: sci"), std::string::npos) << tel->body;
  auto cam = w.http->Get("/api/frame/sci/north.png");
  ASSERT_TRUE(cam);
  EXPECT_EQ(cam->status, 404);
  EXPECT_NE(cam->body.find("north"), std::string::npos) << cam->body;
  auto unreadable = w.http->Get("/api/frame/sci/east.png");
  ASSERT_TRUE(unreadable);
  EXPECT_EQ(unreadable->status, 404);
  EXPECT_NE(unreadable->body.find("cannot be read"), std::string::npos) << unreadable->body;
  auto page = w.http->Get("/no/such/page");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 404);
  EXPECT_NE(page->body.find("/api/state"), std::string::npos) << page->body;
  auto index = w.http->Get("/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_NE(index->body.find("<html"), std::string::npos);
}

TEST(WebServer, EventStreamSendsASnapshotThenTheTelescopeThatChanged) {
  Served w;
  w.server->ingest(reply("lvm.skye.guider", {{"status_labels", "IDLE"}}));
  std::string text;
  std::atomic<bool> saw_snapshot{false};
  std::thread reader([&] {
    auto [h, p] = host_port(*w.server);
    httplib::Client c(h, p);
    c.Get("/api/events", [&](const char* data, std::size_t n) {
      text.append(data, n);
      if (text.find("event: snapshot") != std::string::npos) saw_snapshot = true;
      return text.find("event: telescope") == std::string::npos;
    });
  });
  for (int i = 0; i < 500 && !saw_snapshot; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(saw_snapshot.load());
  w.server->ingest(reply("lvm.sci.guider", {{"status_labels", "FOCUSING"}}));
  reader.join();
  const std::size_t at = text.find("event: telescope\ndata: ");
  ASSERT_NE(at, std::string::npos) << text;
  const std::size_t end = text.find('\n', at + 23);
  const Json t = Json::parse(text.substr(at + 23, end - at - 23));
  EXPECT_EQ(t["name"], "sci");
  EXPECT_EQ(t["status"], Json({"FOCUSING"}));
  EXPECT_NE(text.find("\"skye\""), std::string::npos);  // in the snapshot
}

TEST(WebServer, AClientThatNeverReadsNeitherBlocksIngestNorGrowsAQueue) {
  WebOptions o;
  o.max_log_queue = 50;
  o.max_clients = 1;
  Served w(o);
  auto [h, p] = host_port(*w.server);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(p));
  ::inet_pton(AF_INET, h.c_str(), &addr.sin_addr);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string get = "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_EQ(::send(fd, get.data(), get.size(), 0), static_cast<ssize_t>(get.size()));
  for (int i = 0; i < 500 && w.server->stats().clients == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(w.server->stats().clients, 1);
  // A second stream beyond max_clients is refused at once.
  auto second = w.http->Get("/api/events");
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 503);
  // Thousands of frames with warnings while the client reads nothing: ingest returns each time.
  const std::string note(2000, 'x');
  for (int i = 1; i <= 3000; ++i) {
    w.server->ingest(reply("lvm.sci.guider", {{"measured_pointing",
                                               {{"frameno", i},
                                                {"radec_offset", {0.1, 0.1}},
                                                {"mode", "guide"},
                                                {"measured", true},
                                                {"note", note}}}}));
    w.server->ingest(reply("lvm.sci.guider", {{"text", "warning " + std::to_string(i)}}, 'w'));
  }
  const WebStats st = w.server->stats();
  EXPECT_EQ(st.replies, 6000u);
  EXPECT_GT(st.coalesced_updates, 0u);
  // The log keeps at most 50 events per client: most of the 3000 warnings never reached it.
  EXPECT_GT(st.dropped_updates, 1500u);
  ::close(fd);
}

// A float frame with NaN pixels (a masked frame) renders: NaN is black, not a crash.
TEST(WebServer, AFrameWithNanPixelsRenders) {
  image::ImageF img(200, 100);
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) img.at(x, y) = (x + y) % 7 == 0 ? std::nanf("") : 1000.0f + x;
  auto png = render_frame_png(img, 1024);
  ASSERT_TRUE(png) << png.error().message;
  EXPECT_EQ(png->width, 200);
  EXPECT_EQ(png->binning, 1);
  EXPECT_FALSE(render_frame_png(image::ImageF(), 1024));
  EXPECT_FALSE(render_frame_png(img, 0));
}

// An AMQP sender is any bytes: one that is not an LVM actor name is not a telescope, and the
// server answers as before.
TEST(WebServer, ASenderThatIsNotAnActorNameChangesNothing) {
  Served w;
  w.server->ingest(reply(std::string("lvm.\xff\xfe.guider"), {{"status_labels", "IDLE"}}));
  w.server->ingest(reply("lvm.sci<script>.guider", {{"status_labels", "IDLE"}}));
  auto res = w.http->Get("/api/state");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200);
  EXPECT_TRUE(Json::parse(res->body)["telescopes"].empty());
  EXPECT_EQ(w.server->stats().replies, 2u);
}

TEST(WebServer, BadOptionsNameTheFieldAndABusyPortIsUnavailable) {
  for (const char* listen : {"nohost", "127.0.0.1:70000", "127.0.0.1:x", ":80"}) {
    WebOptions o;
    o.listen = listen;
    auto s = WebServer::start(o);
    ASSERT_FALSE(s) << listen;
    EXPECT_EQ(s.error().code, core::ErrorCode::kInvalidArgument);
    EXPECT_NE(s.error().message.find("WebOptions.listen"), std::string::npos);
  }
  WebOptions o;
  o.max_clients = 0;
  auto s = WebServer::start(o);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("max_clients"), std::string::npos);
  Served first;
  WebOptions again;
  again.listen = first.server->address();
  auto busy = WebServer::start(again);
  ASSERT_FALSE(busy);
  EXPECT_EQ(busy.error().code, core::ErrorCode::kUnavailable);
}

}  // namespace
}  // namespace lvmagp::web::testing
