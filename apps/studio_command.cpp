// forestpilot studio RECORDING... [--labeller NAME] [--port 8780] [--slowdown 3]
//
// Serves the studio's relabelling page for recorded flights (docs/teaching.md) until Ctrl-C: a
// person replays each flight at a third of real time and steers; their commands become the
// frames' labels (source "human"), saved as they go.
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>

#include "apps/commands.hpp"
#include "apps/run_options.hpp"
#include "apps/studio_args.hpp"
#include "apps/vehicle_args.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot::app {
namespace {

struct StudioCommandArgs {
  std::vector<std::string> recordings;
  StudioArgs studio;
  double seconds = 0.0;
};

void run_studio(const StudioCommandArgs& a) {
  StopSignals signals;
  studio::StudioServer server(a.studio.options());
  std::vector<int> ids;
  for (const auto& path : a.recordings) ids.push_back(server.add_recording(path));
  server.start();
  print_studio_address(server, "relabel " + std::to_string(ids.size()) + " recording(s)");
  auto report = [&] {
    for (std::size_t k = 0; k < ids.size(); ++k)
      std::printf("%s: %lld of %lld frames labelled\n", a.recordings[k].c_str(),
                  static_cast<long long>(server.labelled(ids[k])),
                  static_cast<long long>(server.frames(ids[k])));
    std::fflush(stdout);
  };
  report();
  const auto start = std::chrono::steady_clock::now();
  while (!StopSignals::flag()->load()) {
    if (a.seconds > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.seconds))
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  server.stop();
  report();
}

}  // namespace

void add_studio_command(CLI::App& app) {
  auto a = std::make_shared<StudioCommandArgs>();
  auto* cmd = app.add_subcommand(
      "studio", "Serve the page where a person relabels recorded flights at a third of real time");
  cmd->add_option("recordings", a->recordings, "Recordings to relabel (.db)")->required();
  a->studio.add_to(*cmd, "");
  cmd->add_option("--seconds", a->seconds, "Stop after this long (0: at Ctrl-C)")
      ->capture_default_str();
  cmd->callback([a] { run_studio(*a); });
}

}  // namespace forestpilot::app
