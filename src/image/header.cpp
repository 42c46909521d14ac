#include <cmath>

#include "image/image.hpp"

namespace lvmagp::image {

namespace {
bool repeatable(const std::string& key) {
  return key == "COMMENT" || key == "HISTORY" || key.empty();
}

const char* type_name(const HeaderCard::Value& v) {
  switch (v.index()) {
    case 0:
      return "a string";
    case 1:
      return "a real number";
    case 2:
      return "an integer";
    default:
      return "a logical";
  }
}

core::Error wrong_type(const std::string& key, const HeaderCard& card, const char* wanted) {
  return core::Error{core::ErrorCode::kParse,
                     "header card " + key + " is " + type_name(card.value) + ", not " + wanted};
}

core::Error missing(const std::string& key) {
  return core::Error{core::ErrorCode::kNotFound, "header has no card " + key};
}
}  // namespace

void Header::set(const std::string& key, HeaderCard::Value value, std::string comment) {
  if (!repeatable(key)) {
    for (auto& card : cards_) {
      if (card.key == key) {
        card.value = std::move(value);
        if (!comment.empty()) card.comment = std::move(comment);
        return;
      }
    }
  }
  cards_.push_back(HeaderCard{key, std::move(value), std::move(comment)});
}

void Header::add_comment(std::string text) {
  cards_.push_back({"COMMENT", std::move(text), {}});
}
void Header::add_history(std::string text) {
  cards_.push_back({"HISTORY", std::move(text), {}});
}

bool Header::erase(const std::string& key) {
  const auto before = cards_.size();
  std::erase_if(cards_, [&](const HeaderCard& c) { return c.key == key; });
  return cards_.size() != before;
}

void Header::merge(const Header& other) {
  for (const auto& card : other.cards_) {
    if (repeatable(card.key)) {
      cards_.push_back(card);
    } else {
      set(card.key, card.value, card.comment);
    }
  }
}

const HeaderCard* Header::find(const std::string& key) const {
  for (const auto& card : cards_) {
    if (card.key == key) return &card;
  }
  return nullptr;
}

core::Result<double> Header::get_double(const std::string& key) const {
  const HeaderCard* card = find(key);
  if (!card) return tl::unexpected(missing(key));
  if (auto* d = std::get_if<double>(&card->value)) return *d;
  if (auto* i = std::get_if<std::int64_t>(&card->value)) return static_cast<double>(*i);
  return tl::unexpected(wrong_type(key, *card, "a number"));
}

core::Result<std::int64_t> Header::get_int(const std::string& key) const {
  const HeaderCard* card = find(key);
  if (!card) return tl::unexpected(missing(key));
  if (auto* i = std::get_if<std::int64_t>(&card->value)) return *i;
  if (auto* d = std::get_if<double>(&card->value); d && std::floor(*d) == *d) {
    return static_cast<std::int64_t>(*d);
  }
  return tl::unexpected(wrong_type(key, *card, "an integer"));
}

core::Result<std::string> Header::get_string(const std::string& key) const {
  const HeaderCard* card = find(key);
  if (!card) return tl::unexpected(missing(key));
  if (auto* s = std::get_if<std::string>(&card->value)) return *s;
  return tl::unexpected(wrong_type(key, *card, "a string"));
}

core::Result<bool> Header::get_bool(const std::string& key) const {
  const HeaderCard* card = find(key);
  if (!card) return tl::unexpected(missing(key));
  if (auto* b = std::get_if<bool>(&card->value)) return *b;
  return tl::unexpected(wrong_type(key, *card, "a logical"));
}

double Header::get_double_or(const std::string& key, double fallback) const {
  auto v = get_double(key);
  return v ? *v : fallback;
}

}  // namespace lvmagp::image
