// apps/lvmagp/commands.hpp: the lvmagp command line, one subcommand per commands_<name>.cpp.
//
// Subcommands are wiring only: parse options (CLI11), call the libraries, print results. Each
// add_<name>_command registers its subcommand on the root app; its callback writes to ctx.out
// and ctx.err and sets ctx.exit_code (0 success; 1 a valid "no" such as an unsolved frame;
// 2 bad arguments or input). run() is what main() calls, and what tests call in-process.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace lvmagp::app {

struct Context {
  std::ostream& out;
  std::ostream& err;
  int exit_code = 0;
};

void add_render_command(CLI::App& app, Context& ctx);
void add_coords_command(CLI::App& app, Context& ctx);
void add_send_command(CLI::App& app, Context& ctx);
void add_shell_command(CLI::App& app, Context& ctx);
void add_actor_command(CLI::App& app, Context& ctx);
void add_solve_command(CLI::App& app, Context& ctx);
void add_index_command(CLI::App& app, Context& ctx);
void add_catalog_command(CLI::App& app, Context& ctx);
void add_sim_command(CLI::App& app, Context& ctx);
// The instrument kinds of `lvmagp actor` (commands_sim.cpp), added to its group.
void add_instrument_actor_commands(CLI::App& actor_group, Context& ctx);
// `lvmagp actor guider` (commands_guider.cpp), added to the same group.
void add_guider_actor_command(CLI::App& actor_group, Context& ctx);
void add_detect_command(CLI::App& app, Context& ctx);
void add_darkmap_command(CLI::App& app, Context& ctx);
void add_demo_command(CLI::App& app, Context& ctx);
void add_survey_command(CLI::App& app, Context& ctx);
void add_run_command(CLI::App& app, Context& ctx);
void add_pointing_command(CLI::App& app, Context& ctx);
void add_web_command(CLI::App& app, Context& ctx);
void add_fuzz_command(CLI::App& app, Context& ctx);

// `lvmagp actor agcam --driver aravis` (commands_agcam_aravis.cpp, no simulator): lvm.<telescope>.
// agcam over GigE Vision cameras, each of `cameras` "NAME=ARAVIS_ID", on the broker of --amqp or
// LVMAGP_AMQP_URL, until SIGINT or SIGTERM. Exit status as `lvmagp actor`.
struct AravisAgcamArgs {
  std::string telescope;
  std::string amqp;
  std::string data_dir;  // empty: lvmcam's /data/agcam (or the user fallback)
  std::vector<std::string> cameras;
};
int run_aravis_agcam(const AravisAgcamArgs& args, Context& ctx);

// `lvmagp actor KIND --driver indi` (commands_indi.cpp).
struct IndiActorArgs {
  std::string kind;  // foc, pwi, km or agcam
  std::string telescope;
  std::string amqp;
  std::string indi = "localhost:7624";  // HOST[:PORT]
  std::string device;
  double steps_per_dt = 500.0;
  double rotator_zero_deg = 0.0;  // km: devices_indi::IndiRotatorOptions
  int rotator_sense = 1;
  std::string config;                // observatory YAML (pwi: the site); empty: LVM at LCO
  std::vector<std::string> cameras;  // agcam: NAME=DEVICE, one INDI camera each
  std::string data_dir;              // agcam: where the frames go (empty: lvmcam's)
};
int run_indi_actor(const IndiActorArgs& args, Context& ctx);

// Parses argv and runs the chosen subcommand; returns the process exit code. Never throws.
int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace lvmagp::app
