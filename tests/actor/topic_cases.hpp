// Topic-exchange routing cases shared by the in-process and the RabbitMQ tests. The expected
// values are the AMQP 0-9-1 topic rules as RabbitMQ documents them ('*' exactly one word, '#'
// zero or more words, words split at '.', empty words are words); the RabbitMQ test checks the
// same table against a real broker, so the in-process bus is held to the broker's behaviour.
#pragma once

#include <string>
#include <vector>

namespace lvmagp::actor::test {

struct TopicCase {
  const char* pattern;
  const char* key;
  bool matches;
};

inline const std::vector<TopicCase>& topic_cases() {
  static const std::vector<TopicCase> cases = {
      {"a.*.c", "a.b.c", true},
      {"a.*.c", "a.c", false},
      {"a.*.c", "a.b.b.c", false},
      {"a.*.c", "a.b.c.d", false},
      {"a.*.c", "a..c", true},  // an empty word is still one word
      {"a.#", "a", true},       // '#' takes zero words
      {"a.#", "a.b", true},
      {"a.#", "a.b.c", true},
      {"a.#", "b.a", false},
      {"a.#", "ab", false},
      {"#.c", "c", true},
      {"#.c", "a.b.c", true},
      {"#.c", "a.b.cd", false},
      {"a.#.c", "a.c", true},
      {"a.#.c", "a.b.d.c", true},
      {"a.#.c", "a.b.d", false},
      {"#", "anything.at.all", true},
      {"*", "one", true},
      {"*", "two.words", false},
      {"command.lvm.sci.pwi", "command.lvm.sci.pwi", true},
      {"command.lvm.sci.pwi", "command.lvm.sci.pwi.x", false},
      {"command.lvm.sci.pwi", "command.lvm.sci", false},
      {"command.lvmnps.#", "command.lvmnps.sp1", true},  // CLU's wide binding (§1.1)
      {"reply.#", "reply..lvm.sci.pwi", true},           // timed commands' empty word
      {"reply.*.lvm.sci.pwi", "reply..lvm.sci.pwi", true},
      {"reply.#", "reply.broadcast", true},
      {"reply.#", "command.x", false},
      // '*' and '#' inside longer words are literal characters, not wildcards.
      {"a*.#", "a*.b", true},
      {"a*.#", "ab.b", false},
      {"a.b#", "a.b#", true},
      {"a.b#", "a.bx", false},
      {"a.#", "a.", true},  // "a." is the words "a" and ""
      {".#", ".x", true},   // an empty first word
      {".#", "x", false},
      {"#.#", "a.b", true},
      {"a.*.#", "a", false},  // '*' needs one word even before a '#'
      {"a.*.#", "a.b", true},
  };
  return cases;
}

}  // namespace lvmagp::actor::test
