// The person at the terminal: the takeover and emergency keys, and flying with the arrow keys.
//
// A terminal reports key presses, never releases (held keys arrive as the terminal's key repeat),
// so takeover is a toggle, latched until the person gives control back:
//
//   t / Tab       take over, or give control back to the pilot
//   left, right   while taken over: the command ramps towards full left / right (0.2 per press
//                 or repeat, as a stick would); no arrow for 0.3 s: it ramps back towards 0
//   down, space   while taken over: hover (command 0 at once)
//   l             land (the failsafe's land, latched)
//   e, !          emergency: motors cut (latched)
//
// A device that reports held buttons (the studio's page in a browser: a held key, a gamepad
// button) calls hold() instead, many times a second: its takeover lasts while it is held and
// refreshed, and ends when the person lets go or the device goes silent for kHoldExpiry_s (a
// closed page). Its land and emergency requests latch as the keys' do.
//
// PersonAtKeys is a SafetyMonitor: while taken over, fly() executes the person's command and
// records the frame as an intervention labelled with it (takeover_is_label). Key bytes come from
// TerminalKeys (a tty in raw mode, or any fd: tests write into a pipe). Thread-safe: the drone's
// command thread reads the keys, the control loop asks the monitor.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <span>
#include <vector>

#include "forestpilot/control/controller.hpp"

namespace forestpilot::drivers {

enum class Key { none, left, right, up, down, space, takeover, land, emergency, other };

// Splits terminal bytes into keys (ANSI arrows "ESC [ A..D" and "ESC O A..D"); an escape
// sequence cut between two reads is completed by the next.
class KeyParser {
 public:
  void feed(std::span<const std::uint8_t> bytes, std::vector<Key>& out);

 private:
  std::vector<std::uint8_t> pending_;
};

// Reads keys from `fd` without blocking; a tty is put in raw mode (no echo, no line buffering,
// signals still on: Ctrl-C stays SIGINT) and restored by the destructor.
class TerminalKeys {
 public:
  explicit TerminalKeys(int fd);
  ~TerminalKeys();
  TerminalKeys(const TerminalKeys&) = delete;
  TerminalKeys& operator=(const TerminalKeys&) = delete;
  // The keys pressed since the last call (none when nothing is waiting).
  void poll(std::vector<Key>& out);

 private:
  int fd_;
  bool restore_ = false;
  int saved_flags_ = -1;  // the fd's flags before O_NONBLOCK (shared with the shell)
  std::vector<std::uint8_t> saved_termios_;
  KeyParser parser_;
};

class PersonAtKeys : public SafetyMonitor {
 public:
  static constexpr double kRampPerKey = 0.2;       // command change per arrow press or repeat
  static constexpr double kReleaseAfter_s = 0.3;   // no arrow this long: ramp back to 0
  static constexpr double kReturnPerSecond = 2.0;  // speed of the ramp back to 0 (1/s)

  // A new flight: control back to the pilot, command 0, no land request. The emergency key
  // stays pressed: no flight until the program restarts.
  void begin_flight();
  // Applies keys pressed at time `now_s` (s, any clock that increases).
  void on_keys(std::span<const Key> keys, double now_s);
  // Advances the ramp back to 0 to `now_s`.
  void advance(double now_s);

  static constexpr double kHoldExpiry_s = 0.5;  // a held device silent this long lets go

  // The held device's state now: its command (+ = left, clamped to [-1, 1]) and whether the
  // takeover button is held. Non-finite commands count as 0.
  void hold(double command, bool takeover);
  void request_land() { land_ = true; }
  void request_emergency() { emergency_ = true; }
  // The held device's command while it reports (0 once silent for kHoldExpiry_s): what a person
  // flying a whole demonstration from the page commands.
  double held_command() const;
  // What the person commands when they fly the whole flight: the held device's command while it
  // reports, else the keys' (arrows ramp the command without a takeover being needed).
  double demonstration_command() const;
  void set_demonstrating(bool on) { demonstrating_ = on; }

  // Taken over by the keys (toggle) or by a held device that is still reporting.
  bool taken_over() const;
  bool land_requested() const { return land_.load(); }
  bool emergency_requested() const { return emergency_.load(); }
  double command() const;  // the person's lateral command, + = left

  // ---- SafetyMonitor ----
  bool should_take_over(const PilotInput& input, double proposed) override;
  double takeover_command(const PilotInput& input) override;
  bool takeover_is_label() const override { return true; }
  bool uses_visual_features() const override { return false; }

 private:
  mutable std::mutex mutex_;
  double command_ = 0.0;
  double last_arrow_s_ = -1e9;
  double last_advance_s_ = 0.0;
  std::atomic<bool> taken_over_{false}, land_{false}, emergency_{false}, demonstrating_{false};
  // the held device: its last report (steady clock, s) and what it said
  double held_at_s_ = -1e9;
  double held_command_ = 0.0;
  bool held_takeover_ = false;
  bool held_active_locked() const;
};

// The person as the pilot in control (a demonstration: DAgger's first iteration taught by a
// person): the held device's command while it reports, else the keys' (which need no takeover).
class PersonPilot : public Pilot {
 public:
  // While it lives, the arrow keys fly without a takeover.
  explicit PersonPilot(PersonAtKeys& person) : person_(person) { person_.set_demonstrating(true); }
  ~PersonPilot() override { person_.set_demonstrating(false); }
  PersonPilot(const PersonPilot&) = delete;
  PersonPilot& operator=(const PersonPilot&) = delete;
  double decide(const PilotInput& input) override;
  std::string name() const override { return "human"; }
  bool uses_visual_features() const override { return false; }

 private:
  PersonAtKeys& person_;
};

}  // namespace forestpilot::drivers
