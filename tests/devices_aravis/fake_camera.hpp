// tests/devices_aravis/fake_camera.hpp: Aravis' own fake GigE Vision camera
// (arv-fake-gv-camera-0.8 from Debian's aravis-tools) as a child process on 127.0.0.1, opened by
// address since loopback has no broadcast discovery; the driver and the agcam actor run in a
// RealTimeWorld (tests/support/real_time_world.hpp). Test-only.
//
// A fake camera binds the GVCP port 3956 of its address, so the suite's tests hold a CTest
// RESOURCE_LOCK (tests/CMakeLists.txt); a second one needs a second loopback address
// (ExtraLoopbackAddress: 127.0.0.2 added to lo for the test, which needs CAP_NET_ADMIN). The fake
// renders a diagonal ramp (aravis src/arvfakecamera.c, arv_fake_camera_diagonal_ramp): pixel (x, y)
// of frame f is
// ((x + y + f) * 256 mod 65535) * scale in Mono16 and ((x + y + f) mod 255) * scale in Mono8,
// clamped, scale = 1 + GainRaw + log10(exposure_us / 10000), x and y counted from the ROI origin.
#pragma once

#include <arpa/inet.h>
#include <arv.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../../apps/lvmagp/child_process.hpp"
#include "../support/child_helpers.hpp"
#include "../support/real_time_world.hpp"
#include "actor/executor.hpp"
#include "actor/inprocess_bus.hpp"
#include "core/clock.hpp"

namespace lvmagp::devices_aravis::testing {

inline const char* kFakeCameraBinary = "/usr/bin/arv-fake-gv-camera-0.8";
inline const char* kFakeAddress = "127.0.0.1";
inline const char* kFakeSerial = "LVMFAKE01";

// The fake's ramp value at ROI pixel (x, y) of frame `frame_id` (the GVSP block id), Mono16 or
// Mono8.
inline int fake_ramp(bool mono16, int x, int y, std::int64_t frame_id, double gain_raw,
                     double exposure_us) {
  const double scale = 1.0 + gain_raw + std::log10(exposure_us / 10000.0);
  const std::int64_t k = x + y + frame_id;
  const double v = static_cast<double>(mono16 ? (256 * k) % 65535 : k % 255) * scale;
  return static_cast<int>(std::clamp(v, 0.0, mono16 ? 65535.0 : 255.0));
}

// A controller that dies without letting go: takes the control channel privilege (GVCP WRITEREG,
// GigE Vision 1.2 section 15: register 0x0A00 = 2, control) from a UDP socket of its own and
// closes it without a release, so the camera stays held until its heartbeat time-out. True once
// the camera acknowledged.
inline bool take_control_and_vanish() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(3956);
  ::inet_pton(AF_INET, kFakeAddress, &to.sin_addr);
  timeval wait{0, 500000};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  // key 0x42, flags 0x01 (ack wanted), WRITEREG_CMD 0x0082, length 8, req_id 1; address, value.
  const std::uint8_t cmd[16] = {0x42, 0x01, 0x00, 0x82, 0x00, 0x08, 0x00, 0x01,
                                0x00, 0x00, 0x0A, 0x00, 0x00, 0x00, 0x00, 0x02};
  bool acked = false;
  for (int attempt = 0; attempt < 5 && !acked; ++attempt) {
    ::sendto(fd, cmd, sizeof cmd, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    std::uint8_t ack[64];
    const ssize_t n = ::recv(fd, ack, sizeof ack, 0);
    // status 0, WRITEREG_ACK 0x0083.
    acked = n >= 8 && ack[0] == 0 && ack[1] == 0 && ack[2] == 0x00 && ack[3] == 0x83;
  }
  ::close(fd);
  return acked;
}

// 127.0.0.2 on the loopback interface for the object's life (`ip addr add`, removed again when
// this added it), so a second fake camera has an address of its own. ok() false, with why(), when
// the address cannot be added (no CAP_NET_ADMIN): tests then skip.
class ExtraLoopbackAddress {
 public:
  static constexpr const char* kAddress = "127.0.0.2";
  ExtraLoopbackAddress() {
    if (present()) {
      ok_ = true;
      return;
    }
    added_ = std::system("/usr/sbin/ip addr add 127.0.0.2/32 dev lo 2>/dev/null") == 0;
    ok_ = added_ && present();
  }
  ~ExtraLoopbackAddress() {
    if (added_) (void)std::system("/usr/sbin/ip addr del 127.0.0.2/32 dev lo 2>/dev/null");
  }
  ExtraLoopbackAddress(const ExtraLoopbackAddress&) = delete;
  ExtraLoopbackAddress& operator=(const ExtraLoopbackAddress&) = delete;
  bool ok() const { return ok_; }
  static std::string why() {
    return "cannot add 127.0.0.2 to the loopback interface (ip addr add needs CAP_NET_ADMIN)";
  }

 private:
  // Whether an interface has the address (binding would not tell: all of 127/8 is local, but
  // the fake camera looks for an interface's address).
  static bool present() {
    ifaddrs* list = nullptr;
    if (::getifaddrs(&list) != 0) return false;
    in_addr want{};
    ::inet_pton(AF_INET, kAddress, &want);
    bool found = false;
    for (const ifaddrs* a = list; a != nullptr && !found; a = a->ifa_next) {
      if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
      found = reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr.s_addr == want.s_addr;
    }
    ::freeifaddrs(list);
    return found;
  }
  bool ok_ = false, added_ = false;
};

class FakeCamera {
 public:
  static bool installed() { return std::filesystem::exists(kFakeCameraBinary); }
  explicit FakeCamera(std::string address = kFakeAddress, std::string serial = kFakeSerial)
      : address_(std::move(address)), serial_(std::move(serial)) {}
  const std::string& address() const { return address_; }
  const std::string& serial() const { return serial_; }

  // Starts the fake (with the GenICam file `genicam_xml` instead of its own when given) and waits
  // (at most 20 s) until Aravis can open it.
  ::testing::AssertionResult start(const std::string& genicam_xml = {}) {
    log_ =
        (std::filesystem::temp_directory_path() / ("lvmagp-arv-fake-camera-" + address_ + ".log"))
            .string();
    const std::string& log = log_;
    std::filesystem::remove(log_);
    // Its warnings (writes ignored, heartbeat time-outs) and its stream's starts, stops and frames.
    std::vector<std::string> argv = {kFakeCameraBinary,         "-i", address_, "-s", serial_, "-d",
                                     "device:1,stream-thread:2"};
    if (!genicam_xml.empty()) argv.insert(argv.end(), {"-g", genicam_xml});
    // Ready once Aravis can open it (port 3956 of the address taken: the fake exits).
    const std::string address = address_;
    return lvmagp::testing::spawn_until_ready(
        process_, argv, log,
        [address] {
          GError* error = nullptr;
          ArvCamera* camera = arv_camera_new(address.c_str(), &error);
          if (error != nullptr) g_error_free(error);
          if (camera == nullptr) return false;
          g_object_unref(camera);
          return true;
        },
        std::chrono::milliseconds(200));
  }
  // The end of the fake's log, for a failure's message.
  std::string log_tail(std::size_t bytes = 3000) const {
    const std::string text = lvmagp::testing::slurp(log_);
    return "fake camera log (" + log_ + "):\n" +
           (text.size() > bytes ? text.substr(text.size() - bytes) : text);
  }
  // A cable pull: the camera vanishes without a word.
  void kill_hard() { lvmagp::testing::kill_now(process_); }
  // A stalled link: the camera hears nothing for `d` (SIGSTOP), then takes the packets queued
  // meanwhile; past its heartbeat time-out it has dropped its controller.
  void stall(std::chrono::milliseconds d) {
    ::kill(process_->pid(), SIGSTOP);
    std::this_thread::sleep_for(d);
    ::kill(process_->pid(), SIGCONT);
  }
  ~FakeCamera() { kill_hard(); }

 private:
  std::string address_, serial_;
  std::unique_ptr<app::ChildProcess> process_;
  std::string log_;
};

using actor::testing::kNight;
using actor::testing::RealTimeWorld;

}  // namespace lvmagp::devices_aravis::testing
