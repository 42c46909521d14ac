#include "devices_indi/indi_link.hpp"

#include <libindi/baseclient.h>
#include <libindi/basedevice.h>
#include <libindi/indiproperty.h>
#include <libindi/indipropertyblob.h>
#include <libindi/indipropertylight.h>
#include <libindi/indipropertynumber.h>
#include <libindi/indipropertyswitch.h>
#include <libindi/indipropertytext.h>

#include <algorithm>
#include <csignal>
#include <optional>
#include <set>

#include <fmt/format.h>

#include "devices/worker.hpp"

namespace lvmagp::devices_indi {

using core::ErrorCode;

core::Status IndiOptions::validate() const {
  if (host.empty()) return core::fail(ErrorCode::kInvalidArgument, "IndiOptions.host is empty");
  if (port < 1 || port > 65535)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiOptions.port = {} must be in [1, 65535]", port));
  if (device.empty()) return core::fail(ErrorCode::kInvalidArgument, "IndiOptions.device is empty");
  if (!(connect_timeout_s > 0.0) || !std::isfinite(connect_timeout_s))
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("IndiOptions.connect_timeout_s = {} must be finite and > 0",
                                  connect_timeout_s));
  return core::ok();
}

std::string IndiOptions::where() const {
  return fmt::format("'{}' on {}:{}", device, host, port);
}

namespace {

IndiState state_of(IPState s) {
  switch (s) {
    case IPS_OK:
      return IndiState::kOk;
    case IPS_BUSY:
      return IndiState::kBusy;
    case IPS_ALERT:
      return IndiState::kAlert;
    default:
      return IndiState::kIdle;
  }
}

// A copy of libindi's property, made on its listener thread.
IndiProperty copy_of(INDI::Property p) {
  IndiProperty out;
  out.name = p.getName();
  out.state = state_of(p.getState());
  switch (p.getType()) {
    case INDI_NUMBER:
      out.type = 'n';
      for (const auto& w : INDI::PropertyNumber(p))
        out.elements[w.getName()] = {w.getValue(), w.getMin(), w.getMax(), false, ""};
      break;
    case INDI_SWITCH:
      out.type = 's';
      for (const auto& w : INDI::PropertySwitch(p))
        out.elements[w.getName()].on = w.getState() == ISS_ON;
      break;
    case INDI_TEXT:
      out.type = 't';
      for (const auto& w : INDI::PropertyText(p)) out.elements[w.getName()].text = w.getText();
      break;
    case INDI_LIGHT:
      out.type = 'l';
      for (const auto& w : INDI::PropertyLight(p))
        out.elements[w.getName()].on = w.getState() != IPS_IDLE;
      break;
    case INDI_BLOB:
      out.type = 'b';
      for (const auto& w : INDI::PropertyBlob(p)) {
        out.elements[w.getName()];
        const auto* bytes = static_cast<const std::uint8_t*>(w.getBlob());
        if (bytes != nullptr && w.getBlobLen() > 0) {
          out.blob.assign(bytes, bytes + w.getBlobLen());
          out.blob_format = w.getFormat();
        }
      }
      break;
    default:
      out.type = '?';
  }
  return out;
}

}  // namespace

// What the executor thread knows; touched on that thread only (the client posts to it).
struct IndiLink::Impl : std::enable_shared_from_this<IndiLink::Impl> {
  class Client final : public INDI::BaseClient {
   public:
    Client(std::weak_ptr<Impl> link, std::shared_ptr<actor::detail::PostGuard> guard)
        : link_(std::move(link)), guard_(std::move(guard)) {}
    void newProperty(INDI::Property p) override { deliver(p); }
    void updateProperty(INDI::Property p) override { deliver(p); }
    void removeProperty(INDI::Property p) override {
      post([name = std::string(p.getName())](Impl& l) { l.properties.erase(name); });
    }
    void newMessage(INDI::BaseDevice d, int id) override {
      post([m = d.messageQueue(static_cast<std::size_t>(id))](Impl& l) { l.message = m; });
    }
    void serverDisconnected(int) override {
      post([](Impl& l) { l.on_disconnected(); });
    }
    void newPingReply(std::string uid) override {
      post([uid = std::move(uid)](Impl& l) {
        l.pongs.insert(uid);
        l.wake();
      });
    }

   private:
    void deliver(INDI::Property p) {
      post([v = copy_of(p)](Impl& l) mutable { l.on_property(std::move(v)); });
    }
    template <class F>
    void post(F f) {
      guard_->post([link = link_, f = std::move(f)]() mutable {
        if (auto l = link.lock()) f(*l);
      });
    }
    std::weak_ptr<Impl> link_;
    std::shared_ptr<actor::detail::PostGuard> guard_;
  };

  Impl(const IndiOptions& o, actor::Executor& executor) : options(o), ex(executor) {}

  void on_property(IndiProperty v) {
    auto& slot = properties[v.name];
    v.updates = slot.updates + 1;
    slot = std::move(v);
    wake();
  }
  void on_disconnected() {
    server_connected = false;
    properties.clear();
    wake();
  }
  void wake() {
    std::vector<std::shared_ptr<actor::Event>> w;
    w.swap(waiters);
    for (auto& e : w) e->set();
  }
  // Waits for the next change (a property, a pong, the connection), at most until `deadline`.
  asio::awaitable<core::Status> next_change(core::TimePoint deadline) {
    auto event = std::make_shared<actor::Event>();
    waiters.push_back(event);
    auto wait = event->wait(ex, deadline);
    co_return co_await std::move(wait);
  }
  core::Status not_answering() const {
    return core::fail(ErrorCode::kUnavailable,
                      fmt::format("INDI server {}:{} does not answer (for device '{}')",
                                  options.host, options.port, options.device));
  }
  core::Status unavailable(const std::string& why) const {
    return core::fail(ErrorCode::kUnavailable,
                      fmt::format("INDI device {}: {}", options.where(), why));
  }

  const IndiOptions options;
  actor::Executor& ex;
  std::shared_ptr<Client> client;  // shared with a connect job that may outlive a wait for it
  bool server_connected = false;
  bool connecting = false;  // a connect_server() runs
  std::map<std::string, IndiProperty, std::less<>> properties;
  std::string message;
  std::vector<std::shared_ptr<actor::Event>> waiters;
  std::set<std::string> pongs;
  std::uint64_t pings = 0;
  devices::detail::Worker worker;  // last: joined first
};

IndiLink::IndiLink(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

IndiLink::~IndiLink() {
  if (impl_->client) impl_->client->disconnectServer(0);
}

core::Result<std::unique_ptr<IndiLink>> IndiLink::create(const IndiOptions& options,
                                                         actor::Executor& executor) {
  if (auto s = options.validate(); !s) return tl::unexpected(s.error());
  // libindi writes to the server through a stdio stream (no MSG_NOSIGNAL): a server that died
  // would end this process with SIGPIPE instead of failing the write.
  std::signal(SIGPIPE, SIG_IGN);
  auto impl = std::make_shared<Impl>(options, executor);
  return std::unique_ptr<IndiLink>(new IndiLink(std::move(impl)));
}

const IndiOptions& IndiLink::options() const {
  return impl_->options;
}

bool IndiLink::connected() const {
  const IndiProperty* c = property("CONNECTION");
  return impl_->server_connected && c != nullptr && c->elements.count("CONNECT") != 0 &&
         c->elements.at("CONNECT").on && c->state != IndiState::kAlert;
}

const std::string& IndiLink::last_message() const {
  return impl_->message;
}

const IndiProperty* IndiLink::property(std::string_view name) const {
  auto it = impl_->properties.find(name);
  return it == impl_->properties.end() ? nullptr : &it->second;
}

core::Result<const IndiProperty*> IndiLink::require(std::string_view name,
                                                    std::string_view element) const {
  const IndiProperty* p = property(name);
  if (p == nullptr)
    return core::fail(ErrorCode::kNotFound, fmt::format("INDI device {} has no property {}",
                                                        impl_->options.where(), name));
  if (!element.empty() && p->elements.find(std::string(element)) == p->elements.end())
    return core::fail(ErrorCode::kNotFound,
                      fmt::format("INDI device {}: property {} has no element {}",
                                  impl_->options.where(), name, element));
  return p;
}

core::Status IndiLink::send_numbers(std::string_view name,
                                    const std::vector<std::pair<std::string, double>>& values) {
  auto p = require(name);
  if (!p) return tl::unexpected(p.error());
  for (const auto& [element, v] : values) {
    auto e = require(name, element);
    if (!e) return tl::unexpected(e.error());
    const IndiElement& el = (*p)->elements.at(element);
    // INDI's min == max means "no range".
    if (!std::isfinite(v) || (el.min < el.max && (v < el.min || v > el.max)))
      return core::fail(ErrorCode::kOutOfRange,
                        fmt::format("INDI device {}: {}.{} = {} is outside [{}, {}]",
                                    impl_->options.where(), name, element, v, el.min, el.max));
  }
  if (!impl_->server_connected) return impl_->unavailable("not connected");
  INDI::BaseDevice device = impl_->client->getDevice(impl_->options.device.c_str());
  INDI::PropertyNumber number = device.getProperty(std::string(name).c_str());
  if (!number.isValid()) return impl_->unavailable(fmt::format("{} went away", name));
  for (const auto& [element, v] : values) {
    auto* w = number.findWidgetByName(element.c_str());
    if (w != nullptr) w->setValue(v);
  }
  impl_->client->sendNewNumber(number);
  return core::ok();
}

core::Status IndiLink::send_switch(std::string_view name, std::string_view element) {
  if (auto e = require(name, element); !e) return tl::unexpected(e.error());
  if (!impl_->server_connected) return impl_->unavailable("not connected");
  INDI::BaseDevice device = impl_->client->getDevice(impl_->options.device.c_str());
  INDI::PropertySwitch sw = device.getProperty(std::string(name).c_str());
  if (!sw.isValid()) return impl_->unavailable(fmt::format("{} went away", name));
  // libindi's per-element sendNewSwitch turns one element on and leaves the others as they were:
  // for a one-of-many switch the driver would then keep the first that is on.
  if (sw.getRule() != ISR_NOFMANY) sw.reset();
  auto* w = sw.findWidgetByName(std::string(element).c_str());
  if (w == nullptr) return impl_->unavailable(fmt::format("{}.{} went away", name, element));
  w->setState(ISS_ON);
  impl_->client->sendNewSwitch(sw);
  return core::ok();
}

void IndiLink::enable_blobs() {
  if (impl_->client) impl_->client->setBLOBMode(B_ALSO, impl_->options.device.c_str(), nullptr);
}

asio::awaitable<core::Status> IndiLink::wait_for(std::string name,
                                                 std::function<bool(const IndiProperty&)> done,
                                                 double limit_s, std::string what) {
  const core::TimePoint deadline = impl_->ex.now() + actor::seconds(limit_s);
  auto impl = impl_;
  for (;;) {
    if (!impl->server_connected)
      co_return impl->unavailable(fmt::format("the server went away while {}", what));
    if (const IndiProperty* p = property(name)) {
      if (done(*p)) co_return core::ok();
      if (p->state == IndiState::kAlert)
        co_return impl->unavailable(
            fmt::format("{} is in Alert while {}{}", name, what,
                        impl->message.empty() ? "" : " (the device said: " + impl->message + ")"));
    }
    auto change = impl->next_change(deadline);
    if (core::Status s = co_await std::move(change); !s) {
      if (s.error().code == ErrorCode::kTimeout)
        co_return core::fail(ErrorCode::kTimeout,
                             fmt::format("INDI device {}: {} not done within {:.0f} s ({})",
                                         impl->options.where(), what, limit_s, name));
      co_return s;
    }
  }
}

// A server that went away without closing (a frozen host, a pulled cable) or whose close has not
// reached the listener thread yet: a ping it must answer.
asio::awaitable<core::Status> IndiLink::ping(double limit_s) {
  auto impl = impl_;
  const std::string uid = fmt::format("lvmagp-{}", ++impl->pings);
  impl->client->sendPingRequest(uid.c_str());
  const core::TimePoint deadline = impl->ex.now() + actor::seconds(limit_s);
  while (impl->server_connected && impl->pongs.count(uid) == 0) {
    auto change = impl->next_change(deadline);
    if (core::Status s = co_await std::move(change); !s) {
      if (s.error().code != ErrorCode::kTimeout) co_return s;
      break;
    }
  }
  if (impl->pongs.erase(uid) != 0) co_return core::ok();
  impl->client->disconnectServer(0);
  impl->on_disconnected();
  co_return impl->not_answering();
}

// Connects a fresh client (libindi's keeps the devices of a server that went away); one at a
// time: callers that come while it runs wait for it.
asio::awaitable<core::Status> IndiLink::connect_server() {
  auto impl = impl_;
  const core::TimePoint deadline =
      impl->ex.now() + actor::seconds(impl->options.connect_timeout_s + 5.0);
  while (impl->connecting) {
    auto change = impl->next_change(deadline);
    if (core::Status s = co_await std::move(change); !s) co_return s;
  }
  if (impl->server_connected) co_return core::ok();
  impl->connecting = true;
  impl->properties.clear();
  impl->client = std::make_shared<Impl::Client>(impl, impl->ex.guard());
  impl->client->setServer(impl->options.host.c_str(), static_cast<unsigned>(impl->options.port));
  impl->client->watchDevice(impl->options.device.c_str());
  impl->client->setConnectionTimeout(
      static_cast<std::uint32_t>(std::ceil(impl->options.connect_timeout_s)), 0);
  auto done = std::make_shared<actor::Event>();
  auto ok = std::make_shared<bool>(false);
  impl->worker.submit([client = impl->client, done, ok, guard = impl->ex.guard()] {
    const bool r = client->connectServer();
    guard->post([done, ok, r] {
      *ok = r;
      done->set();
    });
  });
  auto wait = done->wait(impl->ex, deadline);
  core::Status s = co_await std::move(wait);
  impl->connecting = false;
  impl->server_connected = s && *ok;
  impl->wake();
  co_return impl->server_connected ? core::ok() : impl->not_answering();
}

asio::awaitable<core::Status> IndiLink::ensure_connected() {
  auto impl = impl_;
  if (impl->server_connected && !impl->connecting) {
    auto alive = ping(std::min(impl->options.connect_timeout_s, 3.0));
    if (core::Status s = co_await std::move(alive); !s) co_return s;
  }
  if (!impl->server_connected || impl->connecting) {
    auto c = connect_server();
    if (core::Status s = co_await std::move(c); !s) co_return s;
  }
  auto defined = wait_for(
      "CONNECTION", [](const IndiProperty& p) { return p.elements.count("CONNECT") != 0; },
      impl->options.connect_timeout_s, "waiting for the device");
  if (core::Status s = co_await std::move(defined); !s) {
    if (s.error().code == ErrorCode::kTimeout)
      co_return core::fail(ErrorCode::kNotFound,
                           fmt::format("INDI server {}:{} has no device '{}'", impl->options.host,
                                       impl->options.port, impl->options.device));
    co_return s;
  }
  if (connected()) co_return core::ok();
  if (auto s = send_switch("CONNECTION", "CONNECT"); !s) co_return s;
  auto on = wait_for(
      "CONNECTION",
      [](const IndiProperty& p) {
        return p.state == IndiState::kOk && p.elements.at("CONNECT").on;
      },
      impl->options.connect_timeout_s, "connecting the device");
  co_return co_await std::move(on);
}

asio::awaitable<core::Status> IndiLink::ensure_property(std::string name, std::string kind) {
  auto c = ensure_connected();
  if (core::Status s = co_await std::move(c); !s) co_return s;
  auto defined = wait_for(
      name, [](const IndiProperty&) { return true; }, impl_->options.connect_timeout_s,
      "waiting for " + name);
  if (core::Status s = co_await std::move(defined); !s) {
    if (s.error().code == ErrorCode::kTimeout)
      co_return core::fail(ErrorCode::kNotFound, fmt::format("INDI device {} has no {} (not a {}?)",
                                                             impl_->options.where(), name, kind));
    co_return s;
  }
  co_return core::ok();
}

}  // namespace lvmagp::devices_indi
