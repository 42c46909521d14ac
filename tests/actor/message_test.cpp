// Tests of actor/message.hpp against CLU's definitions (sdss/clu base.py MessageCode, tools.py
// CommandStatus.code_to_status and COMMAND_STATUS_TO_CODE, command.py child commands).
#include "actor/message.hpp"

#include <gtest/gtest.h>

namespace lvmagp::actor {
namespace {

TEST(MessageCode, WireCharactersAreCluOnes) {
  // base.py: RUNNING '>', DONE ':', FAILED 'f', ERROR 'e', CRITICAL '!', INFO 'i', WARNING 'w',
  // DEBUG 'd'.
  EXPECT_EQ(to_char(MessageCode::kRunning), '>');
  EXPECT_EQ(to_char(MessageCode::kDone), ':');
  EXPECT_EQ(to_char(MessageCode::kFailed), 'f');
  EXPECT_EQ(to_char(MessageCode::kError), 'e');
  EXPECT_EQ(to_char(MessageCode::kCritical), '!');
  EXPECT_EQ(to_char(MessageCode::kInfo), 'i');
  EXPECT_EQ(to_char(MessageCode::kWarning), 'w');
  EXPECT_EQ(to_char(MessageCode::kDebug), 'd');
  for (const char* c : {">", "i", "w", "e", "d", ":", "f", "!"}) {
    auto code = message_code_from_string(c);
    ASSERT_TRUE(code) << c;
    EXPECT_EQ(to_string(*code), c);
  }
}

TEST(MessageCode, RejectsNonCluCodes) {
  // There is no 'x' in CLU; the legacy Tron codes are upper case and not accepted; empty and
  // multi-character headers are invalid.
  for (const char* c : {"x", "F", "I", ":>", "", " f"})
    EXPECT_FALSE(message_code_from_string(c)) << c;
}

TEST(MessageCode, TerminalAndFailure) {
  // code_to_status: ':' DONE, 'f' and '!' FAILED are done; 'e' leaves the command running.
  EXPECT_TRUE(is_terminal(MessageCode::kDone));
  EXPECT_TRUE(is_terminal(MessageCode::kFailed));
  EXPECT_TRUE(is_terminal(MessageCode::kCritical));
  for (auto c : {MessageCode::kRunning, MessageCode::kInfo, MessageCode::kWarning,
                 MessageCode::kError, MessageCode::kDebug}) {
    EXPECT_FALSE(is_terminal(c)) << to_char(c);
    EXPECT_FALSE(is_failure(c)) << to_char(c);
  }
  EXPECT_FALSE(is_failure(MessageCode::kDone));
  EXPECT_TRUE(is_failure(MessageCode::kFailed));
  EXPECT_TRUE(is_failure(MessageCode::kCritical));
}

TEST(CommandStatus, StatusToCodeAsCluActors) {
  EXPECT_EQ(code_for_status(CommandStatus::kDone), MessageCode::kDone);
  EXPECT_EQ(code_for_status(CommandStatus::kCancelled), MessageCode::kFailed);
  EXPECT_EQ(code_for_status(CommandStatus::kFailed), MessageCode::kFailed);
  EXPECT_EQ(code_for_status(CommandStatus::kTimedOut), MessageCode::kFailed);
  EXPECT_EQ(code_for_status(CommandStatus::kReady), MessageCode::kInfo);
  EXPECT_EQ(code_for_status(CommandStatus::kRunning), MessageCode::kRunning);
  EXPECT_EQ(code_for_status(CommandStatus::kCancelling), MessageCode::kWarning);
  EXPECT_EQ(code_for_status(CommandStatus::kFailing), MessageCode::kWarning);
  EXPECT_EQ(code_for_status(CommandStatus::kDebug), MessageCode::kDebug);
}

TEST(CommandStatus, CodeToStatusAsCluClients) {
  EXPECT_EQ(status_for_code(MessageCode::kDone), CommandStatus::kDone);
  EXPECT_EQ(status_for_code(MessageCode::kFailed), CommandStatus::kFailed);
  EXPECT_EQ(status_for_code(MessageCode::kCritical), CommandStatus::kFailed);
  EXPECT_EQ(status_for_code(MessageCode::kRunning), CommandStatus::kRunning);
  EXPECT_FALSE(status_for_code(MessageCode::kError));
  EXPECT_FALSE(status_for_code(MessageCode::kInfo));
  EXPECT_TRUE(is_done(CommandStatus::kTimedOut));
  EXPECT_FALSE(is_done(CommandStatus::kFailing));
}

Command sample_command() {
  Command c;
  c.command_id = "0a1b";
  c.commander_id = "lvm.sci.guider.lvm.sci.agcam";
  c.consumer_id = "lvm.sci.agcam";
  c.command_string = "expose 5";
  c.internal = true;
  return c;
}

TEST(Reply, RoutingKeys) {
  const Reply r = make_reply(sample_command(), "lvm.sci.agcam", MessageCode::kInfo);
  EXPECT_EQ(r.routing_key(), "reply.lvm.sci.guider.lvm.sci.agcam");
  EXPECT_TRUE(r.internal);  // inherits the command's internal flag
  Reply b = r;
  b.broadcast = true;
  EXPECT_EQ(b.routing_key(), "reply.broadcast");
  Reply none;  // no command at all
  EXPECT_EQ(none.routing_key(), "reply.broadcast");
  // Timed commands use commander id ".{actor}": an empty topic word, legal (§1.3).
  Command timed = sample_command();
  timed.commander_id = ".lvm.sci.pwi";
  EXPECT_EQ(make_reply(timed, "lvm.sci.pwi", MessageCode::kInfo).routing_key(),
            "reply..lvm.sci.pwi");
}

TEST(Reply, MissingIdsAreVoid) {
  Command c = sample_command();
  c.command_id.clear();
  c.commander_id.clear();
  const Reply r = make_reply(c, "x", MessageCode::kDone);
  EXPECT_FALSE(r.command_id);
  EXPECT_FALSE(r.commander_id);
}

TEST(Reply, MessageKeywordsTextOrError) {
  // BaseCommand: a string message is {"text": m}, or {"error": m} for f and e.
  EXPECT_EQ(dump_json(message_keywords(MessageCode::kDone, "Pong.")), R"({"text": "Pong."})");
  EXPECT_EQ(dump_json(message_keywords(MessageCode::kFailed, "no")), R"({"error": "no"})");
  EXPECT_EQ(dump_json(message_keywords(MessageCode::kError, "no")), R"({"error": "no"})");
  EXPECT_EQ(dump_json(message_keywords(MessageCode::kWarning, "careful")),
            R"({"text": "careful"})");
  Reply r = make_reply(sample_command(), "a", MessageCode::kDone,
                       message_keywords(MessageCode::kDone, "Pong."));
  ASSERT_NE(r.keyword("text"), nullptr);
  EXPECT_EQ(*r.keyword("text"), "Pong.");
  EXPECT_EQ(r.keyword("error"), nullptr);
}

TEST(Reply, ExceptionObjectHasCluKeysInOrder) {
  ExceptionInfo e{"ValueError", "bad", "builtins", "guider.py", 12, {"line 1", "line 2"}};
  EXPECT_EQ(dump_json(exception_keyword(e)),
            R"({"message": "bad", "module": "builtins", "type": "ValueError", "filename": )"
            R"("guider.py", "lineno": 12, "traceback": ["line 1", "line 2"]})");
}

TEST(Reply, ChildCommandTranslation) {
  const Command parent = sample_command();
  Command child = parent;
  child.command_id = "child-id";
  child.commander_id = "other";
  // '>' suppressed.
  EXPECT_FALSE(as_child_reply(make_reply(child, "a", MessageCode::kRunning), parent));
  // ':' with an empty body dropped; with keywords becomes 'i'.
  EXPECT_FALSE(as_child_reply(make_reply(child, "a", MessageCode::kDone), parent));
  auto done = as_child_reply(
      make_reply(child, "a", MessageCode::kDone, message_keywords(MessageCode::kDone, "ok")),
      parent);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->code, MessageCode::kInfo);
  EXPECT_EQ(done->command_id, parent.command_id);
  EXPECT_EQ(done->commander_id, parent.commander_id);
  // 'f' becomes 'e' (not terminal for the parent).
  auto failed = as_child_reply(make_reply(child, "a", MessageCode::kFailed), parent);
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->code, MessageCode::kError);
  // Others pass unchanged, with the parent's ids.
  auto warn = as_child_reply(make_reply(child, "a", MessageCode::kWarning), parent);
  ASSERT_TRUE(warn);
  EXPECT_EQ(warn->code, MessageCode::kWarning);
  EXPECT_EQ(warn->command_id, "0a1b");
}

}  // namespace
}  // namespace lvmagp::actor
