#include "actor/transport.hpp"

#include <array>

namespace lvmagp::actor {
namespace {

constexpr std::size_t kMaxShortString = 255;  // AMQP short string (queue names, routing keys)

// Words of a topic or key, split at '.'; empty words kept. Uses `fixed` for up to its size.
template <std::size_t N>
class Words {
 public:
  explicit Words(std::string_view s) {
    std::size_t start = 0;
    while (true) {
      std::size_t dot = s.find('.', start);
      push(s.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
      if (dot == std::string_view::npos) break;
      start = dot + 1;
    }
  }
  std::size_t size() const { return n_; }
  std::string_view operator[](std::size_t i) const { return i < N ? fixed_[i] : more_[i - N]; }

 private:
  void push(std::string_view w) {
    if (n_ < N) {
      fixed_[n_] = w;
    } else {
      more_.push_back(w);
    }
    ++n_;
  }
  std::array<std::string_view, N> fixed_{};
  std::vector<std::string_view> more_;
  std::size_t n_ = 0;
};

template <class P, class K>
bool match_words(const P& pat, std::size_t pi, const K& key, std::size_t ki) {
  while (pi < pat.size()) {
    if (pat[pi] == "#") {
      // Consecutive '#' are one '#'.
      while (pi + 1 < pat.size() && pat[pi + 1] == "#") ++pi;
      if (pi + 1 == pat.size()) return true;  // trailing '#' takes the rest
      for (std::size_t k = ki; k <= key.size(); ++k) {
        if (match_words(pat, pi + 1, key, k)) return true;
      }
      return false;
    }
    if (ki == key.size()) return false;
    if (pat[pi] != "*" && pat[pi] != key[ki]) return false;
    ++pi;
    ++ki;
  }
  return ki == key.size();
}

}  // namespace

core::Status QueueSpec::validate() const {
  using core::ErrorCode;
  if (name.empty()) return core::fail(ErrorCode::kInvalidArgument, "QueueSpec.name is empty");
  if (name.size() > kMaxShortString) {
    return core::fail(ErrorCode::kInvalidArgument, "QueueSpec.name '" + name + "' is " +
                                                       std::to_string(name.size()) +
                                                       " bytes; AMQP allows at most 255");
  }
  if (binding_keys.empty()) {
    return core::fail(ErrorCode::kInvalidArgument,
                      "QueueSpec.binding_keys of queue '" + name + "' is empty; need at least one");
  }
  for (const std::string& key : binding_keys) {
    if (key.size() > kMaxShortString) {
      return core::fail(ErrorCode::kInvalidArgument,
                        "QueueSpec.binding_keys of queue '" + name + "': a key of " +
                            std::to_string(key.size()) + " bytes; AMQP allows at most 255");
    }
  }
  return core::ok();
}

QueueSpec commands_queue(std::string_view actor_name, CommandBinding binding) {
  QueueSpec spec;
  spec.name = std::string(actor_name) + "_commands";
  spec.binding_keys.push_back(command_routing_key(actor_name) +
                              (binding == CommandBinding::kCluWide ? ".#" : ""));
  return spec;
}

QueueSpec replies_queue(std::string_view client_name, bool own_only) {
  QueueSpec spec;
  spec.name = std::string(client_name) + "_replies";
  spec.binding_keys.push_back(own_only ? "reply.#." + std::string(client_name) + ".#"
                                       : std::string("reply.#"));
  return spec;
}

bool topic_matches(std::string_view pattern, std::string_view routing_key) {
  if (pattern == "#") return true;
  // Fast paths for the bindings CLU uses, without splitting into words: a pattern without
  // wildcard words is an exact key ("command.lvm.sci.pwi"); "<literal>.#" takes the literal
  // itself and every key under it ("reply.#"). A literal may contain '*' or '#' only as parts of
  // longer words ("a#b" is no wildcard), so only whole words are checked.
  auto wildcard_word = [](std::string_view p) {
    for (std::size_t start = 0;;) {
      const std::size_t dot = p.find('.', start);
      const std::size_t end = dot == std::string_view::npos ? p.size() : dot;
      if (end - start == 1 && (p[start] == '*' || p[start] == '#')) return true;
      if (dot == std::string_view::npos) return false;
      start = dot + 1;
    }
  };
  if (pattern.size() >= 2 && pattern.substr(pattern.size() - 2) == ".#") {
    const std::string_view prefix = pattern.substr(0, pattern.size() - 2);
    if (!wildcard_word(prefix)) {
      if (routing_key.size() < prefix.size() || routing_key.substr(0, prefix.size()) != prefix) {
        return false;
      }
      return routing_key.size() == prefix.size() || routing_key[prefix.size()] == '.';
    }
  } else if (!wildcard_word(pattern)) {
    return pattern == routing_key;
  }
  Words<16> pat(pattern);
  Words<16> key(routing_key);
  return match_words(pat, 0, key, 0);
}

std::string_view to_string(ConnectionState state) {
  switch (state) {
    case ConnectionState::kConnecting:
      return "connecting";
    case ConnectionState::kConnected:
      return "connected";
    case ConnectionState::kDisconnected:
      return "disconnected";
    case ConnectionState::kClosed:
      return "closed";
  }
  return "unknown";
}

}  // namespace lvmagp::actor
