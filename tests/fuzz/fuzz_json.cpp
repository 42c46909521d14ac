// libFuzzer target for actor/json.hpp and the command/reply decoders of actor/codec.hpp: parse
// any bytes; whatever parses must dump to text that parses again to the same dump (Python-
// compatible output is a fixed point). The same bytes as a command body and as a reply body
// must decode or fail with a message, and a failed command's `f` reply must stay short (it
// quotes at most a few hundred bytes of the body, never all of it).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "actor/codec.hpp"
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
  Envelope command;
  command.body = std::string(text);
  command.headers.set("command_id", FieldValue{"cid"});
  command.headers.set("commander_id", FieldValue{"fuzz.client"});
  if (auto c = decode_command(command, "fuzz"); !c) {
    if (c.error().message.empty()) std::abort();
    const Reply f = command_decode_failure(command, "fuzz", c.error());
    if (f.code != MessageCode::kFailed || dump_json(f.keywords).size() > 2000) std::abort();
  }
  Envelope reply = encode_reply(Reply{});
  reply.body = std::string(text);
  if (auto r = decode_reply(reply); !r && r.error().message.empty()) std::abort();
  return 0;
}
