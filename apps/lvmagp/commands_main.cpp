#include <exception>
#include <ostream>

#include <CLI/CLI.hpp>

#include "lvmagp/commands.hpp"

namespace lvmagp::app {

int run(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"lvmagp: acquisition, focusing and guiding for the LVM telescopes", "lvmagp"};
  app.require_subcommand(1);
  Context ctx{out, err};
  add_render_command(app, ctx);
  add_coords_command(app, ctx);
  add_send_command(app, ctx);
  add_shell_command(app, ctx);
  add_actor_command(app, ctx);
  add_solve_command(app, ctx);
  add_index_command(app, ctx);
  add_catalog_command(app, ctx);
  add_sim_command(app, ctx);
  add_detect_command(app, ctx);
  add_darkmap_command(app, ctx);
  add_demo_command(app, ctx);
  add_survey_command(app, ctx);
  add_run_command(app, ctx);
  add_pointing_command(app, ctx);
  add_web_command(app, ctx);
  add_fuzz_command(app, ctx);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    // One clear line: which option and what is wrong with it.
    err << "lvmagp: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    err << "lvmagp: " << e.what() << "\n";
    return 2;
  }
  return ctx.exit_code;
}

}  // namespace lvmagp::app
