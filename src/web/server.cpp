#include "web/server.hpp"

#include <httplib.h>

#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <condition_variable>
#include <deque>
#include <list>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "actor/codec.hpp"
#include "image/fits.hpp"
#include "web/assets.hpp"
#include "web/frame_png.hpp"

namespace lvmagp::web {

namespace {

using actor::Json;
using core::ErrorCode;

struct HostPort {
  std::string host;
  int port = 0;
};

core::Result<HostPort> parse_listen(const std::string& listen) {
  const std::size_t colon = listen.rfind(':');
  int port = -1;
  if (colon != std::string::npos && colon > 0) {
    const char* b = listen.data() + colon + 1;
    const char* e = listen.data() + listen.size();
    auto [end, ec] = std::from_chars(b, e, port);
    if (ec != std::errc() || end != e || b == e) port = -1;
  }
  if (port < 0 || port > 65535)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("WebOptions.listen = '{}' must be HOST:PORT (port 0-65535, 0 for "
                                  "any free one), e.g. 127.0.0.1:8080",
                                  listen));
  return HostPort{listen.substr(0, colon), port};
}

// One /api/events stream: what it has not been sent yet.
struct Client {
  bool snapshot_sent = false;
  bool ping = false;
  std::set<std::string> dirty;  // telescopes changed since the last write
  std::deque<std::string> log;  // log events as JSON text
  std::uint64_t dropped_sent = ~std::uint64_t{0};
};

struct CachedFrame {
  std::string filename;
  std::string png;
};

// Text from the wire is valid UTF-8 once parsed, but a dump must never throw.
std::string dump(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string sse(const char* event, const std::string& data) {
  return fmt::format("event: {}\ndata: {}\n\n", event, data);
}

}  // namespace

core::Status WebOptions::validate() const {
  if (auto hp = parse_listen(listen); !hp) return tl::unexpected(hp.error());
  if (max_clients < 1 || max_clients > 64)
    return core::fail(ErrorCode::kInvalidArgument,
                      fmt::format("WebOptions.max_clients = {} must be 1-64", max_clients));
  if (max_frame_width < 16)
    return core::fail(
        ErrorCode::kInvalidArgument,
        fmt::format("WebOptions.max_frame_width = {} must be >= 16", max_frame_width));
  return core::ok();
}

struct WebServer::Impl {
  WebOptions options;
  httplib::Server http;
  std::thread thread;
  std::atomic<bool> listen_ended{false};
  HostPort bound;

  mutable std::mutex mutex;  // everything below
  std::condition_variable cv;
  view::ObservatoryView view;
  std::map<std::string, std::pair<std::uint64_t, std::string>> telescope_text;  // by revision
  std::list<std::shared_ptr<Client>> clients;
  WebStats stats;
  bool stopping = false;

  std::mutex frame_mutex;
  std::map<std::string, CachedFrame> frames;  // "tel/camera"

  explicit Impl(const WebOptions& o) : options(o), view(o.view) {}

  // Callers hold `mutex`.
  const std::string& telescope_json(const view::TelescopeView& t) {
    auto& [revision, text] = telescope_text[t.name];
    if (text.empty() || revision != t.revision) {
      text = dump(view::to_json(t, options.push_guide_points));
      revision = t.revision;
    }
    return text;
  }
  Json server_json() const {
    return Json{{"dropped_updates", stats.dropped_updates},
                {"coalesced_updates", stats.coalesced_updates},
                {"clients", stats.clients}};
  }
  // The state as /api/state and a snapshot send it, each telescope as pushed (its cached text:
  // no telescope is serialised again for a new client).
  std::string state_text() {
    std::string out = "{\"telescopes\":{";
    bool first = true;
    for (const auto& [name, t] : view.telescopes()) {
      out += (first ? "\"" : ",\"") + name + "\":" + telescope_json(t);
      first = false;
    }
    Json events = Json::array();
    for (const auto& e : view.events()) events.push_back(view::to_json(e));
    out += "},\"events\":" + dump(events) +
           ",\"ignored_keywords\":" + std::to_string(view.ignored_keywords()) +
           ",\"revision\":" + std::to_string(view.revision()) +
           ",\"server\":" + dump(server_json()) + "}";
    return out;
  }
  std::string take(Client& c) {
    std::string out;
    if (!c.snapshot_sent) {
      out = sse("snapshot", state_text());
      c.snapshot_sent = true;
      c.dirty.clear();
      c.log.clear();
    }
    for (const auto& name : c.dirty)
      if (const auto* t = view.telescope(name)) out += sse("telescope", telescope_json(*t));
    c.dirty.clear();
    for (const auto& e : c.log) out += sse("log", e);
    c.log.clear();
    if (c.dropped_sent != stats.dropped_updates) {
      out += sse("server", dump(server_json()));
      c.dropped_sent = stats.dropped_updates;
    }
    if (out.empty() && c.ping) out = ": ping\n\n";
    c.ping = false;
    ++stats.pushed_events;
    return out;
  }
  void ingest(const actor::Reply& r) {
    {
      std::lock_guard lock(mutex);
      ++stats.replies;
      const std::uint64_t events_before = view.events_total();
      const std::string changed = view.ingest(r);
      const std::size_t new_events =
          std::min<std::uint64_t>(view.events_total() - events_before, view.events().size());
      if (changed.empty() && new_events == 0) return;
      std::vector<std::string> texts;
      for (std::size_t i = view.events().size() - new_events; i < view.events().size(); ++i)
        texts.push_back(dump(view::to_json(view.events()[i])));
      for (auto& c : clients) {
        if (!changed.empty() && !c->dirty.insert(changed).second) ++stats.coalesced_updates;
        for (const auto& t : texts) c->log.push_back(t);
        while (c->log.size() > options.max_log_queue) {
          c->log.pop_front();
          ++stats.dropped_updates;
        }
      }
    }
    cv.notify_all();
  }

  void routes();
  void events(const httplib::Request&, httplib::Response& res);
  void frame(const httplib::Request& req, httplib::Response& res);
};

namespace {

void not_found(httplib::Response& res, const std::string& text) {
  res.status = 404;
  res.set_content(text + "\n", "text/plain; charset=utf-8");
}

std::string known_telescopes(const view::ObservatoryView& v) {
  std::string names;
  for (const auto& [name, t] : v.telescopes()) names += (names.empty() ? "" : ", ") + name;
  return names.empty() ? "none yet" : names;
}

}  // namespace

void WebServer::Impl::events(const httplib::Request&, httplib::Response& res) {
  auto client = std::make_shared<Client>();
  {
    std::lock_guard lock(mutex);
    // A stream whose browser went away is only found out by writing to it: ping them all.
    for (auto& c : clients) c->ping = true;
    if (static_cast<int>(clients.size()) >= options.max_clients) {
      cv.notify_all();
      res.status = 503;
      res.set_content(
          fmt::format("{} event streams are open (the most this server keeps)\n", clients.size()),
          "text/plain; charset=utf-8");
      return;
    }
    clients.push_back(client);
    stats.clients = static_cast<int>(clients.size());
  }
  cv.notify_all();
  res.set_header("Cache-Control", "no-cache");
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, client](std::size_t, httplib::DataSink& sink) {
        std::string out;
        {
          std::unique_lock lock(mutex);
          cv.wait(lock, [&] {
            return stopping || !client->snapshot_sent || !client->dirty.empty() ||
                   !client->log.empty() || client->ping ||
                   client->dropped_sent != stats.dropped_updates;
          });
          if (stopping) return false;
          out = take(*client);
        }
        return out.empty() || sink.write(out.data(), out.size());
      },
      [this, client](bool) {
        std::lock_guard lock(mutex);
        clients.remove(client);
        stats.clients = static_cast<int>(clients.size());
      });
}

void WebServer::Impl::frame(const httplib::Request& req, httplib::Response& res) {
  const std::string tel = req.matches[1];
  const std::string camera = req.matches[2];
  std::string filename;
  {
    std::lock_guard lock(mutex);
    const auto* t = view.telescope(tel);
    if (t == nullptr)
      return not_found(res,
                       fmt::format("no telescope '{}' (known: {})", tel, known_telescopes(view)));
    auto it = t->frames.find(camera);
    if (it == t->frames.end() || it->second.filename.empty())
      return not_found(res, fmt::format("no frame of camera '{}' of {} yet", camera, tel));
    filename = it->second.filename;
  }
  const std::string key = tel + "/" + camera;
  std::lock_guard lock(frame_mutex);
  CachedFrame& cached = frames[key];
  if (cached.filename != filename) {
    auto img = image::read_fits_image(filename, "RAW");
    if (!img) img = image::read_fits_image(filename);
    if (!img)
      return not_found(res,
                       fmt::format("frame {} cannot be read: {}", filename, img.error().message));
    auto png = render_frame_png(img->pixels, options.max_frame_width);
    if (!png) return not_found(res, png.error().message);
    cached = CachedFrame{filename, std::move(png->png)};
  }
  res.set_header("Cache-Control", "no-cache");
  res.set_content(cached.png, "image/png");
}

void WebServer::Impl::routes() {
  http.Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    std::string text;
    {
      std::lock_guard lock(mutex);
      text = state_text();
    }
    res.set_content(text, "application/json");
  });
  http.Get(
      R"(/api/telescope/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
        std::lock_guard lock(mutex);
        const auto* t = view.telescope(req.matches[1]);
        if (t == nullptr)
          return not_found(res, fmt::format("no telescope '{}' (known: {})",
                                            std::string(req.matches[1]), known_telescopes(view)));
        res.set_content(dump(view::to_json(*t)), "application/json");
      });
  http.Get("/api/events",
           [this](const httplib::Request& req, httplib::Response& res) { events(req, res); });
  http.Get(R"(/api/frame/([^/]+)/([^/]+)\.png)",
           [this](const httplib::Request& req, httplib::Response& res) { frame(req, res); });
  http.Get(".*", [](const httplib::Request& req, httplib::Response& res) {
    if (const Asset* a = find_asset(req.path)) {
      res.set_content(std::string(a->body), std::string(a->content_type));
      return;
    }
    not_found(res, fmt::format("no page {} (the page is /, its data /api/state, /api/events, "
                               "/api/telescope/NAME and /api/frame/TEL/CAMERA.png)",
                               req.path));
  });
  http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (res.body.empty())
      res.set_content(fmt::format("{} {}: status {}\n", req.method, req.path, res.status),
                      "text/plain; charset=utf-8");
  });
}

WebServer::WebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WebServer::~WebServer() {
  stop();
}

core::Result<std::unique_ptr<WebServer>> WebServer::start(const WebOptions& options) {
  if (auto st = options.validate(); !st) return tl::unexpected(st.error());
  auto impl = std::make_unique<Impl>(options);
  impl->bound = *parse_listen(options.listen);
  impl->routes();
  // Each event stream holds a worker for as long as it is open: room for all of them and for the
  // page's other requests besides.
  const int workers = options.max_clients + 6;
  impl->http.new_task_queue = [workers] { return new httplib::ThreadPool(workers); };
  // httplib's default adds SO_REUSEPORT, which lets a second server share a port in use.
  impl->http.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  HostPort& b = impl->bound;
  if (b.port == 0) {
    b.port = impl->http.bind_to_any_port(b.host);
    if (b.port <= 0) b.port = -1;
  } else if (!impl->http.bind_to_port(b.host, b.port)) {
    b.port = -1;
  }
  if (b.port < 0)
    return core::fail(ErrorCode::kUnavailable,
                      fmt::format("cannot listen on {} (in use, or not an address of this host)",
                                  options.listen));
  Impl* p = impl.get();
  impl->thread = std::thread([p] {
    p->http.listen_after_bind();
    p->listen_ended = true;
  });
  return std::unique_ptr<WebServer>(new WebServer(std::move(impl)));
}

void WebServer::ingest(const actor::Reply& reply) {
  impl_->ingest(reply);
}

std::string WebServer::address() const {
  return fmt::format("{}:{}", impl_->bound.host, impl_->bound.port);
}

WebStats WebServer::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

view::ObservatoryView WebServer::snapshot() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->view;
}

void WebServer::stop() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  if (!impl_->thread.joinable()) return;
  // httplib's stop() does nothing before its loop has started: wait for the loop, then stop it.
  while (!impl_->listen_ended && !impl_->http.is_running()) std::this_thread::yield();
  impl_->http.stop();
  impl_->thread.join();
}

core::Result<actor::SubscriptionId> observe(actor::Transport& transport, WebServer& server,
                                            const std::string& queue) {
  return transport.bind(actor::replies_queue(queue), [&server](const actor::Delivery& d) {
    if (!d.envelope) return;
    if (auto r = actor::decode_reply(*d.envelope)) server.ingest(*r);
  });
}

}  // namespace lvmagp::web
