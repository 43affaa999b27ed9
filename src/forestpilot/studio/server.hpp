// The studio's web server: the page (compiled in) and the JSON API of docs/studio-api.md, for
// relabelling recordings and for the live view of a flight.
//
//     StudioServer studio({.labeller = "alice"});
//     studio.add_recording("runs/park/iteration-2.db");
//     studio.start();                     // serves in its own threads
//     std::puts(studio.url().c_str());    // http://127.0.0.1:8780/
//
// Bound to the loopback address by default. Bound anywhere else it makes a random token, and
// refuses (403) every request that does not carry it; url() includes it, for the person to open.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "forestpilot/core/validity.hpp"
#include "forestpilot/studio/live_view.hpp"
#include "forestpilot/studio/relabel.hpp"

namespace forestpilot::studio {

struct StudioOptions {
  std::string host = "127.0.0.1";   // address to bind: 127.0.0.1 (no token) or another (token)
  int port = 8780;                  // 0: any free port (port() says which)
  std::string labeller = "person";  // stored with every label (labels.labeller)
  std::string source = "human";     // label source written
  int slowdown = 3;                 // the replay's default slowdown, 1 to 5
  std::string token;                // empty: none on loopback, a random one elsewhere
  Validity is_valid() const;
};

// True for 127.0.0.1, ::1 and localhost.
bool is_loopback(const std::string& host);

class StudioServer {
 public:
  // Throws forestpilot::Error on invalid options.
  explicit StudioServer(StudioOptions options);
  ~StudioServer();  // stops serving
  StudioServer(const StudioServer&) = delete;
  StudioServer& operator=(const StudioServer&) = delete;

  // Adds a recording to relabel; returns its id. Throws what RelabelRecording throws.
  int add_recording(const std::string& path);
  void clear_recordings();
  // The recording `id`'s frames with a label of the source (0 for an unknown id).
  std::int64_t labelled(int id) const;
  std::int64_t frames(int id) const;
  // The flight shown in the live view (null: none); not owned, must outlive the server's use.
  void set_live(LiveView* live);

  // Binds and serves in a background thread. Throws forestpilot::Error naming the address when
  // it cannot bind (in use, no such address).
  void start();
  void stop();
  int port() const;
  const std::string& token() const;
  std::string url() const;  // http://HOST:PORT/ and ?token=T when there is one

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace forestpilot::studio
