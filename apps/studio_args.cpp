#include "apps/studio_args.hpp"

#include <cstdio>
#include <cstdlib>

#include "apps/option_error.hpp"
#include "forestpilot/core/error.hpp"

namespace forestpilot::app {

void StudioArgs::add_to(CLI::App& cmd, const std::string& prefix) {
  cmd.add_option("--" + prefix + "host", host,
                 "Studio: address to serve the page on (127.0.0.1: this machine only; any other "
                 "needs the printed token)")
      ->capture_default_str();
  cmd.add_option("--" + prefix + "port", port, "Studio: port (0: any free port)")
      ->capture_default_str();
  cmd.add_option("--labeller", labeller,
                 "Studio: the person's name, stored with their labels (default: $USER)");
  cmd.add_option("--slowdown", slowdown,
                 "Studio: the replay's default slowdown, 1 to 5 (3: a third of real time)")
      ->capture_default_str();
}

studio::StudioOptions StudioArgs::options() const {
  studio::StudioOptions o;
  o.host = host;
  o.port = port;
  o.labeller = labeller;
  if (o.labeller.empty()) {
    const char* user = std::getenv("USER");
    o.labeller = user && *user ? user : "person";
  }
  o.slowdown = slowdown;
  static constexpr OptionOfField kOptions[] = {{"labeller", "--labeller"},
                                               {"slowdown", "--slowdown"}};
  if (const Validity v = o.is_valid(); !v)
    throw option_error(v.invalid(), kOptions, "studio options");
  return o;
}

void print_studio_address(const studio::StudioServer& server, const std::string& what) {
  std::printf("studio: %s at %s\n", what.c_str(), server.url().c_str());
  if (!server.token().empty())
    std::printf(
        "studio: requests without the token are refused; replace the address by this "
        "machine's name on another computer\n");
  std::fflush(stdout);
}

}  // namespace forestpilot::app
