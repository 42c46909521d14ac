// tests/support/cdp_pipe.hpp: Debian's chromium, headless, driven over the Chrome DevTools
// Protocol on --remote-debugging-pipe (the browser reads commands on fd 3 and writes replies and
// events on fd 4, each a JSON text ended by a NUL): open a page, evaluate JavaScript in it, take a
// screenshot. No WebSocket and no driver program needed. Test-only.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace lvmagp::testing {

inline const char* kChromium = "/usr/bin/chromium";

class CdpBrowser {
 public:
  using Json = nlohmann::json;

  static bool installed() { return std::filesystem::exists(kChromium); }

  // Starts chromium headless with a profile of its own under `profile_dir`; false when it cannot.
  bool start(const std::string& profile_dir, int width = 1400, int height = 1000) {
    int to[2], from[2];
    if (::pipe(to) != 0 || ::pipe(from) != 0) return false;
    pid_ = ::fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      ::dup2(to[0], 3);
      ::dup2(from[1], 4);
      const int devnull = ::open("/dev/null", O_RDWR);
      ::dup2(devnull, 0);
      ::dup2(devnull, 1);
      ::dup2(devnull, 2);
      for (int fd = 5; fd < 1024; ++fd) ::close(fd);
      const std::string size =
          "--window-size=" + std::to_string(width) + "," + std::to_string(height);
      const std::string profile = "--user-data-dir=" + profile_dir;
      ::execl(kChromium, kChromium, "--headless=new", "--no-sandbox", "--disable-gpu",
              "--disable-dev-shm-usage", "--no-first-run", "--disable-extensions",
              "--remote-debugging-pipe", size.c_str(), profile.c_str(), "about:blank",
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(to[0]);
    ::close(from[1]);
    // A browser that died must fail the call, not kill the test with SIGPIPE.
    ::signal(SIGPIPE, SIG_IGN);
    write_fd_ = to[1];
    read_fd_ = from[0];
    auto target = call("Target.createTarget", {{"url", "about:blank"}});
    if (!target) return false;
    auto attached =
        call("Target.attachToTarget", {{"targetId", (*target)["targetId"]}, {"flatten", true}});
    if (!attached) return false;
    session_ = (*attached)["sessionId"].get<std::string>();
    return call("Runtime.enable", {}, true).has_value() &&
           call("Page.enable", {}, true).has_value();
  }

  ~CdpBrowser() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (write_fd_ >= 0) ::close(write_fd_);
    if (read_fd_ >= 0) ::close(read_fd_);
  }

  bool navigate(const std::string& url) {
    return call("Page.navigate", {{"url", url}}, true).has_value();
  }

  // The value of a JavaScript expression (returnByValue); nullopt on a protocol error or an
  // exception in the page (its text in last_error()).
  std::optional<Json> eval(const std::string& expression) {
    auto r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}}, true);
    if (!r) return std::nullopt;
    if (r->contains("exceptionDetails")) {
      error_ = (*r)["exceptionDetails"].dump();
      return std::nullopt;
    }
    return (*r)["result"].value("value", Json());
  }

  // A PNG of the whole page, written to `path`.
  bool screenshot(const std::string& path) {
    auto h = eval("document.documentElement.scrollHeight");
    if (h && h->is_number())
      call(
          "Emulation.setDeviceMetricsOverride",
          {{"width", 1400}, {"height", h->get<int>()}, {"deviceScaleFactor", 1}, {"mobile", false}},
          true);
    auto shot = call("Page.captureScreenshot", {{"format", "png"}}, true);
    if (!shot) return false;
    const std::string bytes = base64_decode((*shot)["data"].get<std::string>());
    FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return false;
    const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    std::fclose(f);
    return ok;
  }

  // Exceptions the page threw so far (Runtime.exceptionThrown events).
  const std::vector<std::string>& exceptions() const { return exceptions_; }
  const std::string& last_error() const { return error_; }

 private:
  // One command and its reply (its "result"), reading events meanwhile; 30 s at most.
  std::optional<Json> call(const std::string& method, Json params, bool in_session = false) {
    const int id = ++id_;
    Json m = {
        {"id", id}, {"method", method}, {"params", params.is_null() ? Json::object() : params}};
    if (in_session) m["sessionId"] = session_;
    const std::string text = m.dump() + '\0';
    if (::write(write_fd_, text.data(), text.size()) != static_cast<ssize_t>(text.size()))
      return std::nullopt;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < end) {
      auto msg = next_message(end);
      if (!msg) break;
      if (!msg->is_object()) continue;
      if (msg->value("method", "") == "Runtime.exceptionThrown")
        exceptions_.push_back((*msg)["params"]["exceptionDetails"].dump());
      if (msg->value("id", -1) != id) continue;
      if (msg->contains("error")) {
        error_ = (*msg)["error"].dump();
        return std::nullopt;
      }
      return (*msg)["result"];
    }
    error_ = method + ": no reply within 30 s";
    return std::nullopt;
  }

  std::optional<Json> next_message(std::chrono::steady_clock::time_point end) {
    for (;;) {
      const std::size_t nul = buffer_.find('\0');
      if (nul != std::string::npos) {
        Json j = Json::parse(buffer_.substr(0, nul), nullptr, false);
        buffer_.erase(0, nul + 1);
        return j;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{read_fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return std::nullopt;
      char chunk[65536];
      const ssize_t n = ::read(read_fd_, chunk, sizeof chunk);
      if (n <= 0) return std::nullopt;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  static std::string base64_decode(const std::string& in) {
    auto value = [](char c) -> int {
      if (c >= 'A' && c <= 'Z') return c - 'A';
      if (c >= 'a' && c <= 'z') return c - 'a' + 26;
      if (c >= '0' && c <= '9') return c - '0' + 52;
      if (c == '+') return 62;
      if (c == '/') return 63;
      return -1;
    };
    std::string out;
    int bits = 0, acc = 0;
    for (char c : in) {
      const int v = value(c);
      if (v < 0) continue;
      acc = (acc << 6) | v;
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out.push_back(static_cast<char>((acc >> bits) & 0xFF));
      }
    }
    return out;
  }

  pid_t pid_ = -1;
  int write_fd_ = -1;
  int read_fd_ = -1;
  int id_ = 0;
  std::string session_;
  std::string buffer_;
  std::string error_;
  std::vector<std::string> exceptions_;
};

}  // namespace lvmagp::testing
