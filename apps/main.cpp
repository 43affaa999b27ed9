// forestpilot: learn and fly monocular reactive control (Ross et al. 2013) in an embedded forest.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <string>

#include "apps/commands.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"forestpilot: monocular reactive flight for small drones (Ross et al., ICRA 2013)"};
  app.set_version_flag("--version", "forestpilot " + std::string(forestpilot::kVersion));
  app.require_subcommand(1);
  forestpilot::app::add_features_command(app);
  forestpilot::app::add_train_command(app);
  forestpilot::app::add_sim_command(app);
  forestpilot::app::add_fly_command(app);
  forestpilot::app::add_dagger_command(app);
  forestpilot::app::add_evaluate_command(app);
  forestpilot::app::add_reproduce_command(app);
  forestpilot::app::add_emulate_command(app);
  forestpilot::app::add_drone_command(app);
  forestpilot::app::add_studio_command(app);
  forestpilot::app::add_completion_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end here too (exit 0); a bad command line is a user error (exit 2)
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const forestpilot::app::CommandExit& e) {
    return e.code;
  } catch (const forestpilot::Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
