// actor/keyword_model.hpp: what a client knows of other actors' keywords, CLU's Model/ModelSet
// (model.py; reference/lvm-software.md §1.7).
//
// A KeywordModel holds the last value of every keyword one actor has sent, updated from any
// reply of that actor (also broadcasts and replies to other clients' commands). As in CLU: an
// object value is shallow-merged into the stored object; a keyword not in the actor's schema is
// added with in_schema = false; callbacks run on every update, even when the value is unchanged.
// Times are arguments (the caller's clock). Not thread-safe: a model belongs to the thread that
// runs its client's executor; callbacks run on that thread, inside update().
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "actor/json.hpp"
#include "actor/message.hpp"
#include "core/time.hpp"

namespace lvmagp::actor {

struct KeywordValue {
  std::string name;
  Json value;                                // null until first seen
  bool in_schema = true;                     // false: seen but not in the actor's schema
  std::optional<core::TimePoint> last_seen;  // when the last update arrived
};

class KeywordModel;
// (model, keyword just updated).
using KeywordCallback = std::function<void(const KeywordModel&, const KeywordValue&)>;

class KeywordModel {
 public:
  explicit KeywordModel(std::string actor) : actor_(std::move(actor)) {}

  // Installs the actor's schema (the parsed get_schema reply): every property becomes a keyword
  // with a null value and in_schema = true. Values already seen are kept.
  void set_schema(const Json& schema);
  bool has_schema() const { return has_schema_; }

  // Applies every keyword of `keywords` (a JSON object) in order; returns how many were updated.
  std::size_t update(const Json& keywords, core::TimePoint now);

  // The keyword, or nullptr when never seen and not in the schema. Names are case-sensitive.
  const KeywordValue* get(std::string_view name) const;
  // {name: value} of every keyword.
  Json flatten() const;

  // Called after each keyword update (`keyword` empty) or only for `keyword`. Returns an id.
  std::size_t add_callback(KeywordCallback callback, std::string keyword = {});
  bool remove_callback(std::size_t id);

  const std::string& actor() const { return actor_; }
  std::optional<core::TimePoint> last_seen() const { return last_seen_; }

 private:
  struct Callback {
    std::size_t id;
    std::string keyword;
    KeywordCallback fn;
  };
  std::string actor_;
  bool has_schema_ = false;
  std::map<std::string, KeywordValue, std::less<>> keywords_;
  std::vector<std::string> order_;  // first-seen order, for flatten()
  std::vector<Callback> callbacks_;
  std::size_t next_id_ = 1;
  std::optional<core::TimePoint> last_seen_;
};

// Models of many actors, keyed by actor name.
class ModelSet {
 public:
  // `actors` empty: a model is created for every sender seen; otherwise only those actors are
  // tracked (CLU: models=[...]).
  explicit ModelSet(std::vector<std::string> actors = {});

  // Updates the sender's model from a reply (replies with code `f` or `!` too, as CLU's client
  // does for every valid reply). Returns false when the sender is not tracked.
  bool update(const Reply& reply, core::TimePoint now);

  // The model of `actor`, created when tracked and missing; nullptr when not tracked.
  KeywordModel* model(std::string_view actor);
  const KeywordModel* find(std::string_view actor) const;
  bool tracks(std::string_view actor) const;
  std::vector<std::string> actors() const;

 private:
  std::vector<std::string> tracked_;
  std::map<std::string, KeywordModel, std::less<>> models_;
};

}  // namespace lvmagp::actor
