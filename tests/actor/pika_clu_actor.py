#!/usr/bin/python3
"""A tiny CLU actor written with Debian's python3-pika, for driving it from the C++ client.

  pika_clu_actor.py URL NAME LIFETIME_S

Declares sdss_exchange (topic, durable=False, auto_delete=True), the exclusive queues
NAME_commands (bound to command.NAME.#, as CLU's AMQPBaseActor) and NAME_replies (reply.#),
prints READY, and answers commands as CLU's actor does (reply routing key reply.<commander_id>,
headers message_code/commander_id/command_id/sender/internal as str/bool/None, correlation_id,
content_type text/json, timestamp; '>' {} internal first):
  ping      -> ':' {"text": "Pong."}
  add A B   -> 'i' {"text": "adding"}, ':' {"sum": A + B}
  nan       -> ':' {"value": NaN}
  fail      -> 'f' {"error": "asked to fail"}
  quit      -> ':' {"text": "Bye."}, then the actor exits
  anything else -> 'f' {"error": "Command '<body>' does not exist or cannot be parsed."}
Exits after LIFETIME_S seconds at the latest.
"""
import json
import sys
import time

import pika


def main():
    url, name, lifetime = sys.argv[1], sys.argv[2], float(sys.argv[3])
    conn = pika.BlockingConnection(pika.URLParameters(url))
    ch = conn.channel()
    ch.exchange_declare("sdss_exchange", exchange_type="topic", durable=False, auto_delete=True)
    ch.basic_qos(prefetch_count=1)
    ch.queue_declare(name + "_commands", exclusive=True)
    ch.queue_bind(name + "_commands", "sdss_exchange", routing_key="command." + name + ".#")
    ch.queue_declare(name + "_replies", exclusive=True)
    ch.queue_bind(name + "_replies", "sdss_exchange", routing_key="reply.#")

    def write(props_in, headers_in, code, body, internal=False):
        commander = headers_in.get("commander_id")
        command_id = headers_in.get("command_id")
        headers = {"message_code": code, "commander_id": commander, "command_id": command_id,
                   "sender": name, "internal": internal}
        props = pika.BasicProperties(content_type="text/json", correlation_id=command_id,
                                     headers=headers, timestamp=int(time.time()))
        key = "reply." + commander if commander else "reply.broadcast"
        ch.basic_publish("sdss_exchange", key, json.dumps(body), props)

    def on_command(channel, method, props, body):
        channel.basic_ack(method.delivery_tag)
        headers = props.headers or {}
        try:
            cmd = json.loads(body)["command_string"]
        except Exception:
            write(props, headers, "f", {"error": "Could not parse the following as a command"})
            return
        write(props, headers, ">", {}, internal=True)
        words = cmd.split()
        if words == ["ping"]:
            write(props, headers, ":", {"text": "Pong."})
        elif len(words) == 3 and words[0] == "add":
            write(props, headers, "i", {"text": "adding"})
            write(props, headers, ":", {"sum": float(words[1]) + float(words[2])})
        elif words == ["nan"]:
            write(props, headers, ":", {"value": float("nan")})
        elif words == ["fail"]:
            write(props, headers, "f", {"error": "asked to fail"})
        elif words == ["quit"]:
            write(props, headers, ":", {"text": "Bye."})
            quitting.append(True)
        else:
            write(props, headers, "f",
                  {"error": "Command %r does not exist or cannot be parsed." % cmd})

    quitting = []
    ch.basic_consume(name + "_commands", on_command)
    print("READY", flush=True)
    deadline = time.time() + lifetime
    while time.time() < deadline and not quitting:
        conn.process_data_events(time_limit=0.1)
    conn.close()


if __name__ == "__main__":
    main()
