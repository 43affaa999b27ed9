#include "forestpilot/drivers/person_keys.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

namespace forestpilot::drivers {

void KeyParser::feed(std::span<const std::uint8_t> bytes, std::vector<Key>& out) {
  pending_.insert(pending_.end(), bytes.begin(), bytes.end());
  std::size_t i = 0;
  while (i < pending_.size()) {
    const std::uint8_t b = pending_[i];
    if (b == 0x1b) {
      // ESC [ X or ESC O X: an arrow; wait for the rest when cut
      if (i + 1 >= pending_.size()) break;
      const std::uint8_t b1 = pending_[i + 1];
      if (b1 != '[' && b1 != 'O') {
        out.push_back(Key::other);  // a lone escape
        i += 1;
        continue;
      }
      if (i + 2 >= pending_.size()) break;
      const std::uint8_t b2 = pending_[i + 2];
      Key k = Key::other;
      if (b2 == 'A') k = Key::up;
      if (b2 == 'B') k = Key::down;
      if (b2 == 'C') k = Key::right;
      if (b2 == 'D') k = Key::left;
      out.push_back(k);
      i += 3;
      continue;
    }
    Key k = Key::other;
    switch (b) {
      case 't':
      case 'T':
      case '\t':
        k = Key::takeover;
        break;
      case ' ':
        k = Key::space;
        break;
      case 'l':
      case 'L':
        k = Key::land;
        break;
      case 'e':
      case 'E':
      case '!':
        k = Key::emergency;
        break;
      default:
        break;
    }
    out.push_back(k);
    ++i;
  }
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(i));
}

TerminalKeys::TerminalKeys(int fd) : fd_(fd) {
  if (::isatty(fd_)) {
    termios t{};
    if (::tcgetattr(fd_, &t) == 0) {
      saved_termios_.resize(sizeof(t));
      std::memcpy(saved_termios_.data(), &t, sizeof(t));
      t.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);  // ISIG stays: Ctrl-C is SIGINT
      t.c_cc[VMIN] = 0;
      t.c_cc[VTIME] = 0;
      restore_ = ::tcsetattr(fd_, TCSANOW, &t) == 0;
    }
  }
  saved_flags_ = ::fcntl(fd_, F_GETFL, 0);
  if (saved_flags_ >= 0) ::fcntl(fd_, F_SETFL, saved_flags_ | O_NONBLOCK);
}

TerminalKeys::~TerminalKeys() {
  if (saved_flags_ >= 0) ::fcntl(fd_, F_SETFL, saved_flags_);
  if (restore_) {
    termios t{};
    std::memcpy(&t, saved_termios_.data(), sizeof(t));
    ::tcsetattr(fd_, TCSANOW, &t);
  }
}

void TerminalKeys::poll(std::vector<Key>& out) {
  std::uint8_t buf[64];
  while (true) {
    const ssize_t n = ::read(fd_, buf, sizeof(buf));
    if (n <= 0) break;
    parser_.feed({buf, static_cast<std::size_t>(n)}, out);
  }
}

void PersonAtKeys::on_keys(std::span<const Key> keys, double now_s) {
  std::lock_guard lock(mutex_);
  for (const Key k : keys) {
    switch (k) {
      case Key::takeover:
        taken_over_ = !taken_over_.load();
        command_ = 0.0;
        break;
      case Key::left:
      case Key::right:
        if (!taken_over_ && !demonstrating_) break;
        command_ = std::clamp(command_ + (k == Key::left ? kRampPerKey : -kRampPerKey), -1.0, 1.0);
        last_arrow_s_ = now_s;
        break;
      case Key::down:
      case Key::space:
        command_ = 0.0;
        break;
      case Key::land:
        land_ = true;
        break;
      case Key::emergency:
        emergency_ = true;
        break;
      default:
        break;
    }
  }
  last_advance_s_ = std::max(last_advance_s_, now_s);
}

namespace {
double steady_now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

void PersonAtKeys::hold(double command, bool takeover) {
  std::lock_guard lock(mutex_);
  held_at_s_ = steady_now_s();
  held_command_ = std::isfinite(command) ? std::clamp(command, -1.0, 1.0) : 0.0;
  held_takeover_ = takeover;
}

bool PersonAtKeys::held_active_locked() const {
  return steady_now_s() - held_at_s_ < kHoldExpiry_s;
}

double PersonAtKeys::held_command() const {
  std::lock_guard lock(mutex_);
  return held_active_locked() ? held_command_ : 0.0;
}

bool PersonAtKeys::taken_over() const {
  if (taken_over_.load()) return true;
  std::lock_guard lock(mutex_);
  return held_takeover_ && held_active_locked();
}

void PersonAtKeys::begin_flight() {
  std::lock_guard lock(mutex_);
  held_takeover_ = false;
  taken_over_ = false;
  land_ = false;
  command_ = 0.0;
}

void PersonAtKeys::advance(double now_s) {
  std::lock_guard lock(mutex_);
  const double dt = std::max(0.0, now_s - last_advance_s_);
  last_advance_s_ = std::max(last_advance_s_, now_s);
  if (now_s - last_arrow_s_ < kReleaseAfter_s) return;
  const double step = kReturnPerSecond * dt;
  command_ = command_ > 0 ? std::max(0.0, command_ - step) : std::min(0.0, command_ + step);
}

double PersonAtKeys::demonstration_command() const {
  std::lock_guard lock(mutex_);
  return held_active_locked() ? held_command_ : command_;
}

double PersonAtKeys::command() const {
  std::lock_guard lock(mutex_);
  // a held takeover flies the held device's command; the keys' otherwise
  if (!taken_over_.load() && held_takeover_ && held_active_locked()) return held_command_;
  return command_;
}

bool PersonAtKeys::should_take_over(const PilotInput&, double) {
  return taken_over();
}

double PersonAtKeys::takeover_command(const PilotInput&) {
  return command();
}

double PersonPilot::decide(const PilotInput&) {
  return person_.demonstration_command();
}

}  // namespace forestpilot::drivers
