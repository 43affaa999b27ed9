// forestpilot features FRAME.png [--prev PREV.png] [--grid 15x7] [--format text|json|csv]
#include "apps/commands.hpp"

namespace forestpilot::app {

void add_features_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("features", "Print the feature vector of one camera frame");
  cmd->callback([] {});
}

}  // namespace forestpilot::app
