// libFuzzer target for actor/json.hpp: parse any bytes; whatever parses must dump to text that
// parses again to the same dump (Python-compatible output is a fixed point).
// (The codec is left out: actor/envelope.hpp does not yet compile with clang 14.)
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "actor/json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lvmagp::actor;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto value = parse_json(text);
  if (value) {
    const std::string once = dump_json(*value);
    auto again = parse_json(once);
    if (!again || dump_json(*again) != once) std::abort();
  }
  return 0;
}
