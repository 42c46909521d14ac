#include "actor/keyword_model.hpp"

#include <algorithm>

namespace lvmagp::actor {

void KeywordModel::set_schema(const Json& schema) {
  has_schema_ = true;
  auto props = schema.find("properties");
  if (props == schema.end() || !props->is_object()) return;
  for (auto it = props->begin(); it != props->end(); ++it) {
    auto [pos, inserted] = keywords_.try_emplace(it.key());
    if (inserted) {
      pos->second.name = it.key();
      order_.push_back(it.key());
    }
    pos->second.in_schema = true;
  }
}

std::size_t KeywordModel::update(const Json& keywords, core::TimePoint now) {
  if (!keywords.is_object()) return 0;
  last_seen_ = now;
  std::size_t n = 0;
  for (auto it = keywords.begin(); it != keywords.end(); ++it) {
    auto [pos, inserted] = keywords_.try_emplace(it.key());
    KeywordValue& kv = pos->second;
    if (inserted) {
      kv.name = it.key();
      kv.in_schema = false;
      order_.push_back(it.key());
    }
    if (kv.value.is_object() && it->is_object()) {
      Json merged = kv.value;  // copy, then update: CLU's shallow merge
      for (auto jt = it->begin(); jt != it->end(); ++jt) merged[jt.key()] = *jt;
      kv.value = std::move(merged);
    } else {
      kv.value = *it;
    }
    kv.last_seen = now;
    ++n;
    // Copy: a callback may add or remove callbacks.
    const std::vector<Callback> callbacks = callbacks_;
    for (const Callback& cb : callbacks) {
      if (cb.keyword.empty() || cb.keyword == kv.name) cb.fn(*this, kv);
    }
  }
  return n;
}

const KeywordValue* KeywordModel::get(std::string_view name) const {
  auto it = keywords_.find(name);
  return it == keywords_.end() ? nullptr : &it->second;
}

Json KeywordModel::flatten() const {
  Json out = Json::object();
  for (const std::string& name : order_) out[name] = keywords_.find(name)->second.value;
  return out;
}

std::size_t KeywordModel::add_callback(KeywordCallback callback, std::string keyword) {
  callbacks_.push_back({next_id_, std::move(keyword), std::move(callback)});
  return next_id_++;
}

bool KeywordModel::remove_callback(std::size_t id) {
  auto it = std::find_if(callbacks_.begin(), callbacks_.end(),
                         [id](const Callback& c) { return c.id == id; });
  if (it == callbacks_.end()) return false;
  callbacks_.erase(it);
  return true;
}

ModelSet::ModelSet(std::vector<std::string> actors) : tracked_(std::move(actors)) {}

bool ModelSet::tracks(std::string_view actor) const {
  if (tracked_.empty()) return !actor.empty();
  return std::find(tracked_.begin(), tracked_.end(), actor) != tracked_.end();
}

KeywordModel* ModelSet::model(std::string_view actor) {
  if (!tracks(actor)) return nullptr;
  auto it = models_.find(actor);
  if (it == models_.end()) {
    it = models_.emplace(std::string(actor), KeywordModel(std::string(actor))).first;
  }
  return &it->second;
}

const KeywordModel* ModelSet::find(std::string_view actor) const {
  auto it = models_.find(actor);
  return it == models_.end() ? nullptr : &it->second;
}

bool ModelSet::update(const Reply& reply, core::TimePoint now) {
  KeywordModel* m = model(reply.sender);
  if (m == nullptr) return false;
  m->update(reply.keywords, now);
  return true;
}

std::vector<std::string> ModelSet::actors() const {
  std::vector<std::string> out;
  for (const auto& [name, m] : models_) out.push_back(name);
  return out;
}

}  // namespace lvmagp::actor
