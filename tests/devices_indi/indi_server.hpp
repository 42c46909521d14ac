// tests/devices_indi/indi_server.hpp: indiserver (Debian's indi-bin) with INDI's own simulator
// drivers as a child process on a free TCP port (and its own local socket, so servers of tests
// running at once do not meet), and indi_getprop as an independent reader of what the server
// holds. indiserver 1.9.9 cannot bind to loopback only: it listens on every interface, on a
// random high port, for the test's length. Test-only.
#pragma once

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "../../apps/lvmagp/child_process.hpp"
#include "../support/child_helpers.hpp"
#include "devices_indi/indi_link.hpp"

namespace lvmagp::devices_indi::testing {

inline const char* kIndiServer = "/usr/bin/indiserver";

// A TCP port nobody listens on now (the kernel's pick, released at once).
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool accepts(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

class IndiServer {
 public:
  static bool installed() { return std::filesystem::exists(kIndiServer); }

  // Starts indiserver with `drivers` (e.g. indi_simulator_focus) on port() (a free one the first
  // time, the same one again after stop()) and waits, at most 20 s, until it accepts.
  ::testing::AssertionResult start(const std::vector<std::string>& drivers) {
    if (port_ == 0) port_ = free_port();
    const std::string log = (std::filesystem::temp_directory_path() /
                             ("lvmagp-indiserver-" + std::to_string(port_) + ".log"))
                                .string();
    // The drivers keep their configuration (a parked mount stays parked) in $HOME/.indi: one
    // home per server, so no test inherits another's.
    const std::string home =
        (std::filesystem::temp_directory_path() / ("lvmagp-indi-home-" + std::to_string(port_)))
            .string();
    std::filesystem::remove_all(home);
    std::filesystem::create_directories(home);
    std::vector<std::string> argv = {"/usr/bin/env",
                                     "HOME=" + home,
                                     kIndiServer,
                                     "-p",
                                     std::to_string(port_),
                                     "-u",
                                     "/tmp/lvmagp-indiserver-" + std::to_string(port_),
                                     "-r",
                                     "0"};
    argv.insert(argv.end(), drivers.begin(), drivers.end());
    const int port = port_;
    return lvmagp::testing::spawn_until_ready(
        process_, argv, log, [port] { return accepts(port); }, std::chrono::milliseconds(100));
  }
  // Its drivers are its children: they exit on the closed pipe.
  void kill_hard() { lvmagp::testing::kill_now(process_); }
  ~IndiServer() { kill_hard(); }
  int port() const { return port_; }
  // The link options of `device` on this server (by 127.0.0.1).
  IndiOptions link(const std::string& device, double connect_timeout_s = 10.0) const {
    IndiOptions o;
    o.host = "127.0.0.1";
    o.port = port_;
    o.device = device;
    o.connect_timeout_s = connect_timeout_s;
    return o;
  }

  // "DEVICE.PROPERTY.ELEMENT" as indi_getprop reads it from the server, "" when it cannot.
  std::string getprop(const std::string& what) const {
    const std::string cmd =
        "/usr/bin/indi_getprop -1 -t 3 -p " + std::to_string(port_) + " '" + what + "' 2>/dev/null";
    std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(cmd.c_str(), "r"), ::pclose);
    if (!pipe) return "";
    std::string out;
    std::array<char, 256> buf{};
    while (std::fgets(buf.data(), buf.size(), pipe.get()) != nullptr) out += buf.data();
    while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
    return out;
  }

  // Sets "DEVICE.PROPERTY.ELEMENT=VALUE" as another client would; false when indi_setprop fails.
  bool setprop(const std::string& spec) const {
    const std::string cmd = "/usr/bin/indi_setprop -t 3 -p " + std::to_string(port_) + " '" + spec +
                            "' >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
  }

 private:
  int port_ = 0;
  std::unique_ptr<app::ChildProcess> process_;
};

}  // namespace lvmagp::devices_indi::testing
