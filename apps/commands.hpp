// The forestpilot command line: one add_*_command() per subcommand, each in its own file.
//
// Commands are thin: parse options, call the library, print a summary. A user error is thrown as
// forestpilot::Error and main() prints it and exits with status 2. Exit status 4: the command
// stopped at a stage that waits for somebody (DAgger waiting for labels); --resume continues.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace forestpilot::app {

// Thrown by a command to end with `code` after it printed why.
struct CommandExit {
  int code = 0;
};
inline constexpr int kExitWaiting = 4;

void add_features_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_sim_command(CLI::App& app);
void add_fly_command(CLI::App& app);
void add_dagger_command(CLI::App& app);
void add_evaluate_command(CLI::App& app);
void add_reproduce_command(CLI::App& app);
void add_emulate_command(CLI::App& app);
void add_drone_command(CLI::App& app);
void add_studio_command(CLI::App& app);
void add_completion_command(CLI::App& app);  // after every other command

// The bash completion script of `app`'s commands and options, for `program`.
std::string bash_completion(const CLI::App& app, const std::string& program);

}  // namespace forestpilot::app
