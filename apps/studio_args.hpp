// The studio's options on the command line (studio, fly --studio, dagger --teacher human).
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "forestpilot/studio/server.hpp"

namespace forestpilot::app {

struct StudioArgs {
  std::string host = "127.0.0.1";
  int port = 8780;
  std::string labeller;  // empty: $USER, else "person"
  int slowdown = 3;
  // `flag_name` (e.g. "--studio-") prefixes the address options of commands that fly.
  void add_to(CLI::App& cmd, const std::string& prefix);
  studio::StudioOptions options() const;  // throws Error naming the option
};

// Prints the page's address on stdout (flushed: scripts read it) and what the token is for.
void print_studio_address(const studio::StudioServer& server, const std::string& what);

}  // namespace forestpilot::app
