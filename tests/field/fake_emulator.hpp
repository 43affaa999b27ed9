// The emulator of the tests' fake drone kind (../drivers/fake_drone.hpp), registered as any
// emulator is (emulators/emulated_drone.hpp), with nothing in src/ naming it.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>

#include "../drivers/fake_drone.hpp"
#include "forestpilot/emulators/emulated_drone.hpp"

namespace forestpilot::testing {

// The fake kind's emulator: a server in the test that takes off at once and flies forward with
// a lateral input of 0.2, and takes every frame without sending it anywhere.
class FakeServer : public emulators::ProtocolServer {
 public:
  explicit FakeServer(const emulators::EmulatorOptions& o) : options_(o) {}
  void receive(double timeout_s, emulators::DroneInputs& in, bool) override {
    std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s));
    if (!took_off_) in.takeoff = took_off_ = true;
    in.motion = in.forward = true;
    in.lateral = 0.2;
    ++in.motions;
  }
  bool send_frame(std::span<const std::uint8_t>, bool, std::int64_t, double) override {
    return true;
  }
  void send_telemetry(const emulators::DroneTelemetry&) override {}
  void send_garbage(std::span<const std::uint8_t>) override {}
  std::optional<std::string> client_host() const override { return std::nullopt; }
  bool video_started() const override { return true; }
  std::string url() const override {
    return "fakecopter://" + options_.host + ":7001?state=7002&video=7003";
  }
  int stream_width() const override { return 320; }
  int stream_height() const override { return 240; }

 private:
  emulators::EmulatorOptions options_;
  bool took_off_ = false;
};

// Registers the fake kind and its emulator once per test program.
inline void register_fake_emulator() {
  static std::once_flag once;
  std::call_once(once, [] {
    fake_drone_kind();
    emulators::EmulatedDrone d;
    d.scheme = "fakecopter";
    d.land_after_s = 30.0;
    d.state_port_help = "the test's, 7002";
    d.video_port_help = "the test's, 7003";
    d.make_server = [](const emulators::EmulatorOptions& o) {
      return std::make_unique<FakeServer>(o);
    };
    emulators::register_emulated_drone(std::move(d));
  });
}

}  // namespace forestpilot::testing
