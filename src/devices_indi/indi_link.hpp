// devices_indi/indi_link.hpp: one INDI device on an INDI server (indiserver, KStars/Ekos' protocol)
// through libindi's client (INDI::BaseClient), as the drivers in devices_indi see it.
//
// The link watches one device: every property the server defines or updates for it is kept as a
// value (IndiProperty: its state and elements, a number's value with its min and max, a switch's
// on, a text, a BLOB's bytes), on the Executor's thread, the last value only. ensure_connected()
// connects to the server when not connected (the first time, or after it went away) and switches
// the device's CONNECTION on when it is off, then waits until the device answers. Commands are
// sent without waiting (INDI has no reply); wait_for() waits until a property satisfies a
// condition, as a driver waits for a move's state to go from Busy to Ok.
//
// Errors (core::Error, naming the device and the server HOST:PORT): a server that does not
// answer or goes away, kUnavailable (pending waits end with it); a device or property the server
// does not define within connect_timeout_s, kNotFound; a number outside its min/max,
// kOutOfRange; a property going to Alert while waited on, kUnavailable with the device's last
// message; a wait that runs out, kTimeout. Nothing throws; every wait is bounded on the injected
// clock.
//
// Threads: call it on the Executor's thread, which must outlive it. libindi calls back on its
// own listener thread; those callbacks only copy the property and post it to the executor. The
// blocking connectServer() runs on a worker thread the link owns. create() sets SIGPIPE to be
// ignored, process-wide: libindi writes without MSG_NOSIGNAL, and a server that went away must be
// a failed write (an error naming it), not the end of the process.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <asio/awaitable.hpp>

#include "actor/executor.hpp"
#include "core/result.hpp"

namespace lvmagp::devices_indi {

struct IndiOptions {
  std::string host = "localhost";
  int port = 7624;     // INDI's
  std::string device;  // e.g. "Focuser Simulator"
  // Connecting to the server, and waiting for the device and its properties, s. Default 10.
  double connect_timeout_s = 10.0;
  core::Status validate() const;
  std::string where() const;  // "'DEVICE' on HOST:PORT"
};

enum class IndiState { kIdle, kOk, kBusy, kAlert };

struct IndiElement {
  double value = std::nan("");  // number
  double min = std::nan(""), max = std::nan("");
  bool on = false;  // switch (or a light not Idle)
  std::string text;
};

struct IndiProperty {
  std::string name;
  char type = 'n';  // n number, s switch, t text, l light, b BLOB
  IndiState state = IndiState::kIdle;
  std::map<std::string, IndiElement> elements;
  std::vector<std::uint8_t> blob;  // the last BLOB's bytes, and its format (".fits")
  std::string blob_format;
  std::uint64_t updates = 0;  // times the server sent it
};

class IndiLink {
 public:
  static core::Result<std::unique_ptr<IndiLink>> create(const IndiOptions& options,
                                                        actor::Executor& executor);
  ~IndiLink();
  IndiLink(const IndiLink&) = delete;
  IndiLink& operator=(const IndiLink&) = delete;

  const IndiOptions& options() const;
  // Connected and answering: a server already connected must answer a ping (at most 3 s);
  // one that does not is dropped (kUnavailable) and connected afresh by the next call.
  asio::awaitable<core::Status> ensure_connected();
  // ensure_connected(), then waits (connect_timeout_s) until the device defines `name`: kNotFound
  // "INDI device ... has no NAME (not a KIND?)" when it does not (a driver of another kind).
  asio::awaitable<core::Status> ensure_property(std::string name, std::string kind);
  bool connected() const;

  // The property as last sent by the server, nullptr when the device has none (yet).
  const IndiProperty* property(std::string_view name) const;
  // The same, or kNotFound naming the device, the property (and the element when given).
  core::Result<const IndiProperty*> require(std::string_view name,
                                            std::string_view element = {}) const;

  // New values for some elements of a number property (each checked against its min/max).
  core::Status send_numbers(std::string_view name,
                            const std::vector<std::pair<std::string, double>>& values);
  // Turns `element` of a switch property on (the others of a one-of-many rule go off).
  core::Status send_switch(std::string_view name, std::string_view element);
  // Asks the server for the device's BLOBs (Also: with the other properties).
  void enable_blobs();

  // Waits until `done` holds for the property, at most `limit_s`. A property in Alert fails
  // (kUnavailable, with the device's last message) unless `done` accepts it.
  asio::awaitable<core::Status> wait_for(std::string name,
                                         std::function<bool(const IndiProperty&)> done,
                                         double limit_s, std::string what);
  // The device's last message ("" when none).
  const std::string& last_message() const;

 private:
  struct Impl;
  explicit IndiLink(std::shared_ptr<Impl> impl);
  asio::awaitable<core::Status> ping(double limit_s);
  asio::awaitable<core::Status> connect_server();
  std::shared_ptr<Impl> impl_;
};

}  // namespace lvmagp::devices_indi
