// forestpilot: learn and fly monocular reactive control (Ross et al. 2013) in an embedded forest.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <string_view>

#include "apps/commands.hpp"
#include "forestpilot/cluster/mpi_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/version.hpp"
#include "forestpilot/deep/cnn.hpp"

namespace {

// Under mpirun every rank runs the command; rank 0 alone prints results and progress, any rank
// prints its error, and an error on one rank ends the job on every rank (no rank waits for it).
int fail(int code, const std::string& prefix, const char* what) {
  const forestpilot::Team* team = nullptr;
  try {
    team = &forestpilot::process_team();
  } catch (const forestpilot::Error&) {
    // MPI did not start: this process is alone
  }
  if (!team || team->size() == 1) {
    std::cerr << prefix << what << "\n";
    return code;
  }
  // one write, so that the line does not interleave with what mpirun prints of the abort
  const std::string line = prefix + "(rank " + std::to_string(team->rank()) + " of " +
                           std::to_string(team->size()) + ") " + what + "\n";
  std::fputs(line.c_str(), stderr);
  std::fflush(stderr);
  team->abort(code);
  return code;  // (abort() does not return)
}

// The subcommands that share their work over MPI ranks (docs/cluster.md); the others would have
// every rank do the same thing into the same files.
bool runs_on_ranks(std::string_view subcommand) {
  for (const char* name : {"dagger", "evaluate", "reproduce", "train", "completion"})
    if (subcommand == name) return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const forestpilot::Team& team = forestpilot::process_team();
    if (team.size() > 1) {
      const char* subcommand = nullptr;
      for (int i = 1; i < argc && !subcommand; ++i)
        if (argv[i][0] != '-') subcommand = argv[i];
      if (subcommand && !runs_on_ranks(subcommand))
        throw forestpilot::Error(std::string(subcommand) +
                                 " runs in one process; start it without mpirun (dagger, "
                                 "evaluate, reproduce and train share their work over ranks)");
    }
    if (!team.leader()) std::freopen("/dev/null", "w", stdout);
    forestpilot::register_deep_learning();  // --learner cnn, forestpilot-cnn policy files
  } catch (const forestpilot::Error& e) {
    return fail(2, "error: ", e.what());
  }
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
    return fail(2, "error: ", e.what());
  } catch (const std::exception& e) {
    return fail(3, "internal error: ", e.what());
  }
  return 0;
}
