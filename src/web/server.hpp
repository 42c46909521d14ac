// web/server.hpp: `lvmagp web`'s HTTP server (cpp-httplib): one live page of the observatory,
// built from the actors' replies only (view::ObservatoryView), read-only: it never commands an
// actor.
//
// Endpoints (docs/web.md): "/" and "/assets/..." the page (web/assets.hpp); "/api/state" the whole
// view as JSON; "/api/telescope/<name>" one telescope; "/api/events" Server-Sent Events (a
// `snapshot` event, then `telescope` events with one telescope's state when it changes, `log`
// events, and `server` events with the counters); "/api/frame/<tel>/<camera>.png" the latest
// frame of a camera (web/frame_png.hpp), read from the file its lvmcam reply named. Anything else,
// an unknown telescope or a camera without a frame: 404 with a text saying what is known.
//
// Load: updates are coalesced per client, never queued without bound: a client that reads slowly
// gets each changed telescope's latest state once (the states it skipped are counted in
// `coalesced_updates`) and at most `max_log_queue` log events (older ones dropped and counted in
// `dropped_updates`).
// Serialisation is done once per change for all clients (a snapshot and /api/state reuse each
// telescope's pushed text, its last `push_guide_points` points; /api/telescope/<name> has all).
// At most `max_clients` event streams, more get 503; the server's thread pool has room for them
// and for the page's other requests. Frames are rendered once per frame and cached.
// Threads: ingest() from any thread (the transport's delivery thread); it takes one mutex for the
// fold and never blocks on a client. HTTP requests run on httplib's thread pool. stop() (and the
// destructor) end every stream and join the server thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "actor/message.hpp"
#include "actor/transport.hpp"
#include "core/result.hpp"
#include "view/observatory_view.hpp"

namespace lvmagp::web {

struct WebOptions {
  std::string listen = "127.0.0.1:8080";  // HOST:PORT; port 0 picks a free one
  int max_clients = 6;                    // concurrent /api/events streams, 1-64
  std::size_t max_log_queue = 200;        // per client
  std::size_t push_guide_points = 720;    // guide points per pushed telescope (1 h at 5 s)
  int max_frame_width = 1024;             // PNG width, frame pixels are block-averaged to fit
  view::ViewOptions view{20000, 500};

  core::Status validate() const;
};

struct WebStats {
  int clients = 0;
  std::uint64_t dropped_updates = 0;    // log events a slow client lost
  std::uint64_t coalesced_updates = 0;  // telescope states a slow client skipped (it got the newer)
  std::uint64_t pushed_events = 0;
  std::uint64_t replies = 0;
};

class WebServer {
 public:
  // Binds options.listen and starts serving; kInvalidArgument for bad options, kUnavailable when
  // the address cannot be bound.
  static core::Result<std::unique_ptr<WebServer>> start(const WebOptions& options);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  void ingest(const actor::Reply& reply);
  std::string address() const;  // HOST:PORT as bound
  WebStats stats() const;
  view::ObservatoryView snapshot() const;  // a copy of the view
  void stop();

 private:
  struct Impl;
  explicit WebServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Subscribes `server` to every reply on `transport` (queue `queue`, bound to reply.#, as any CLU
// client's replies queue is): the server's ingest runs on the transport's delivery thread.
core::Result<actor::SubscriptionId> observe(actor::Transport& transport, WebServer& server,
                                            const std::string& queue);

}  // namespace lvmagp::web
