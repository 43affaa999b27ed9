// The forestpilot command line: one add_*_command() per subcommand, each in its own file.
//
// Commands are thin: parse options, call the library, print a summary. A user error is thrown as
// forestpilot::Error and main() prints it and exits with status 2.
#pragma once

#include <CLI/CLI.hpp>

namespace forestpilot::app {

void add_features_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_sim_command(CLI::App& app);
void add_fly_command(CLI::App& app);
void add_dagger_command(CLI::App& app);
void add_evaluate_command(CLI::App& app);
void add_reproduce_command(CLI::App& app);

}  // namespace forestpilot::app
