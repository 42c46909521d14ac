// actor/codec.hpp: Command and Reply values <-> the fields of an AMQP message, exactly as CLU
// writes and reads them (client.py, actor.py; reference/lvm-software.md §1.2, 1.3, 1.10).
//
// The message is an actor::Envelope (actor/envelope.hpp), which the transports move. Header
// values keep CLU's types: str -> string (AMQP long string `S`), bool -> bool (`t`), None -> Void
// (`V`), int -> int64. Decoding follows CLU's defaults for missing fields and reports anything CLU
// would choke on as a core::Error (kParse) whose message is fit for an `f` reply or a log line.
// Pure functions, thread-safe; nothing throws.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "actor/envelope.hpp"
#include "actor/message.hpp"
#include "core/result.hpp"

namespace lvmagp::actor {

// "{client}_replies", "{actor}_commands" (§1.1). command_routing_key() and the reply keys are in
// actor/envelope.hpp.
std::string replies_queue_name(std::string_view client);
std::string commands_queue_name(std::string_view actor);

// A command as AMQPClient.send_command publishes it: routing key command.{consumer_id}, body
// {"command_string": ...}, correlation_id = command_id, reply_to = "{client_name}_replies",
// headers command_id, commander_id, internal, write_to_log.
Envelope encode_command(const Command& command, std::string_view client_name);

// A command as AMQPBaseActor.new_command reads it, for the actor `actor_name` (which becomes
// consumer_id). Missing headers take CLU's defaults: commander_id and command_id "" (CLU: None),
// internal false, write_to_log true; a missing command_string is "" (which the parser answers
// with `f`). A command_id sent as an integer is accepted as its decimal text. Errors (kParse):
// a body that is not JSON or not an object, a command_string that is not a string, a header of
// the wrong type (e.g. internal as a string).
core::Result<Command> decode_command(const Envelope& wire, std::string_view actor_name);

// The `f` reply an actor sends when decode_command fails, carrying whatever ids the headers had:
// {"error": "Could not parse the following as a command: '<actor> <body>': <reason>"}.
Reply command_decode_failure(const Envelope& wire, std::string_view actor_name,
                             const core::Error& error);

// A reply as AMQPBaseActor._write_internal publishes it: routing key Reply::routing_key(),
// body json.dumps(keywords), correlation_id = command_id (absent without a command), timestamp,
// headers message_code, commander_id, command_id, sender, internal (ids void without a command).
Envelope encode_reply(const Reply& reply);
// The same, moving the reply's ids and sender into the envelope instead of copying them.
Envelope encode_reply(Reply&& reply);

// A reply as AMQPReply (client.py) reads it. Errors (kParse), i.e. messages a CLU client drops:
// no message_code header or an unknown code; a non-empty command_id header that differs from
// the correlation_id (or comes without one); a body that is not a JSON object. The command id is
// the correlation id; a missing sender is "".
core::Result<Reply> decode_reply(const Envelope& wire);

}  // namespace lvmagp::actor
