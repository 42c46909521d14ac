// ===== codec and parser (clu) ==================================================================
// To be pasted into (or #included by) bench/actor_bench.cpp inside its anonymous namespace; it
// needs actor/codec.hpp, actor/json.hpp, actor/message.hpp, actor/parser.hpp, <functional>,
// <limits>, <string>. One BENCHMARK per function.

lvmagp::actor::CommandParser make_guider_parser() {
  using namespace lvmagp::actor;
  using T = ParamType;
  CommandDef root = CommandDef::group("command-parser");
  for (const char* verb : {"ping", "version", "status", "stop", "corrections", "reset-pixel"}) {
    root.add({.name = verb,
              .handler = std::function<int(const Json&)>([](const Json&) { return 0; })});
  }
  // lvmguider's `guide` shape.
  root.add(
      {.name = "guide",
       .help = "Starts the guide loop.",
       .params = {argument("RA", {.type = T::float_type(), .required = false}),
                  argument("DEC", {.type = T::float_type(), .required = false}),
                  option({"--exposure-time", "-t"}, {.type = T::float_type(), .default_value = 5.0}),
                  option({"--reference-pixel"}, {.type = T::float_type(), .nargs = 2}),
                  option({"--guide-tolerance"}, {.type = T::float_type(), .default_value = 1.0}),
                  flag({"--apply-corrections/--no-apply-corrections"}, {.default_value = true}),
                  option({"--mode"}, {.type = T::choice({"auto", "manual"}), .default_value = "auto"})},
       .handler = std::function<int(const Json&)>([](const Json& v) { return v.empty() ? 0 : 1; })});
  return CommandParser("lvm.sci.guider", root);
}

// Parse + dispatch of a typical command: --help rewrite check, shlex, resolve, convert, call.
void BM_Parser_ParseAndDispatchGuide(benchmark::State& state) {
  using namespace lvmagp::actor;
  const CommandParser parser = make_guider_parser();
  const std::string body =
      "guide 150.25 -20.5 -t 10 --reference-pixel 2500 1000 --no-apply-corrections";
  for (auto _ : state) {
    auto parsed = parser.parse(body);
    const auto* h = std::any_cast<std::function<int(const Json&)>>(&parsed->command->handler);
    benchmark::DoNotOptimize((*h)(parsed->values));
  }
}
BENCHMARK(BM_Parser_ParseAndDispatchGuide);

void BM_Parser_ParseAndDispatchPing(benchmark::State& state) {
  using namespace lvmagp::actor;
  const CommandParser parser = make_guider_parser();
  for (auto _ : state) {
    auto parsed = parser.parse("ping");
    const auto* h = std::any_cast<std::function<int(const Json&)>>(&parsed->command->handler);
    benchmark::DoNotOptimize((*h)(parsed->values));
  }
}
BENCHMARK(BM_Parser_ParseAndDispatchPing);

lvmagp::actor::Reply typical_guider_reply() {
  using namespace lvmagp::actor;
  Command c;
  c.command_id = "6f1c2a9e-4b7d-4c1e-9a57-0d3e2b1f8c44";
  c.commander_id = "lvm.sci.guider.lvm.sci.agcam";
  Reply r = make_reply(c, "lvm.sci.guider", MessageCode::kInfo);
  r.keywords["measured_pointing"] =
      Json{{"ra", 150.2500123},  {"dec", -20.4999871}, {"radec_offset", Json::array({0.12, -0.34})},
           {"separation", 0.36}, {"mode", "guide"},     {"fwhm", 1.42},
           {"n_sources", 37}};
  r.keywords["correction_applied"] =
      Json::array({0.1, -0.3, std::numeric_limits<double>::quiet_NaN()});
  r.timestamp_s = 1765620000;
  return r;
}

void BM_Codec_EncodeReply(benchmark::State& state) {
  const auto r = typical_guider_reply();
  for (auto _ : state) benchmark::DoNotOptimize(lvmagp::actor::encode_reply(r));
}
BENCHMARK(BM_Codec_EncodeReply);

void BM_Codec_DecodeReply(benchmark::State& state) {
  const auto e = lvmagp::actor::encode_reply(typical_guider_reply());
  for (auto _ : state) benchmark::DoNotOptimize(lvmagp::actor::decode_reply(e));
}
BENCHMARK(BM_Codec_DecodeReply);

// ===== end of codec and parser (clu) ===========================================================
