#include "forestpilot/core/team.hpp"

#include <cstdlib>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

class SoloTeam final : public Team {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void barrier() const override {}
  void broadcast(std::string&) const override {}
  std::vector<std::string> gather(const std::string& text) const override { return {text}; }
  void send(int, std::span<const double>) const override {
    throw Error("a single process has no other rank to send to");
  }
  void receive(int, std::span<double>) const override {
    throw Error("a single process has no other rank to receive from");
  }
  [[noreturn]] void abort(int code) const override { std::exit(code); }
};

}  // namespace

const Team& solo_team() {
  static const SoloTeam team;
  return team;
}

}  // namespace forestpilot
