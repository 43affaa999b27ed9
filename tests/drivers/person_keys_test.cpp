// Tests src/forestpilot/drivers/person_keys.cpp: terminal bytes to keys, the takeover toggle, the
// ramp of the arrow keys, land and emergency; keys written into a pipe as a terminal would.
#include "forestpilot/drivers/person_keys.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <string>
#include <thread>

namespace forestpilot::drivers {
namespace {

std::vector<Key> parse(const std::string& bytes) {
  KeyParser p;
  std::vector<Key> out;
  p.feed({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, out);
  return out;
}

TEST(KeyParser, ArrowsLettersAndCutSequences) {
  EXPECT_EQ(parse("\x1b[D\x1b[C\x1bOA\x1b[B"),
            (std::vector<Key>{Key::left, Key::right, Key::up, Key::down}));
  EXPECT_EQ(parse("t l e ! \t"),
            (std::vector<Key>{Key::takeover, Key::space, Key::land, Key::space, Key::emergency,
                              Key::space, Key::emergency, Key::space, Key::takeover}));
  // an escape sequence split over two reads
  KeyParser p;
  std::vector<Key> out;
  const std::uint8_t a[] = {0x1b, '['}, b[] = {'D', 'x'};
  p.feed(a, out);
  EXPECT_TRUE(out.empty());
  p.feed(b, out);
  EXPECT_EQ(out, (std::vector<Key>{Key::left, Key::other}));
}

TEST(PersonAtKeys, TakeoverTogglesAndArrowsRampThenReturn) {
  PersonAtKeys person;
  Observation obs;
  const PilotInput input{obs, {}, 0.0};
  EXPECT_FALSE(person.should_take_over(input, 0.3));
  const Key left[] = {Key::left};
  person.on_keys(left, 0.0);  // arrows do nothing before takeover
  EXPECT_EQ(person.command(), 0.0);
  const Key t[] = {Key::takeover};
  person.on_keys(t, 0.1);
  EXPECT_TRUE(person.should_take_over(input, 0.3));
  EXPECT_TRUE(person.takeover_is_label());
  // held left: the terminal's key repeat, every 30 ms
  for (int i = 0; i < 3; ++i) person.on_keys(left, 0.2 + 0.03 * i);
  EXPECT_NEAR(person.takeover_command(input), 0.6, 1e-12);
  for (int i = 0; i < 10; ++i) person.on_keys(left, 0.3 + 0.03 * i);
  EXPECT_EQ(person.command(), 1.0);  // clamped
  // released: held for 0.3 s, then back towards 0 at 2 per second
  person.advance(0.75);
  EXPECT_EQ(person.command(), 1.0);
  person.advance(1.0);
  EXPECT_NEAR(person.command(), 0.5, 1e-9);
  person.advance(2.0);
  EXPECT_EQ(person.command(), 0.0);
  person.on_keys(t, 2.1);
  EXPECT_FALSE(person.should_take_over(input, 0.0));
}

TEST(PersonAtKeys, LandAndEmergencyLatch) {
  PersonAtKeys person;
  const Key l[] = {Key::land}, e[] = {Key::emergency};
  person.on_keys(l, 0.0);
  EXPECT_TRUE(person.land_requested());
  EXPECT_FALSE(person.emergency_requested());
  person.on_keys(e, 0.1);
  EXPECT_TRUE(person.emergency_requested());
}

TEST(PersonAtKeys, AHeldDeviceTakesOverWhileItReportsAndLetsGoWhenSilent) {
  PersonAtKeys p;
  const Observation obs;
  const PilotInput input{obs, {}, 0.0};
  p.hold(0.4, false);
  EXPECT_FALSE(p.should_take_over(input, 0.0));  // steering without the button: no takeover
  EXPECT_DOUBLE_EQ(p.held_command(), 0.4);
  p.hold(2.0, true);  // clamped
  EXPECT_TRUE(p.should_take_over(input, 0.0));
  EXPECT_DOUBLE_EQ(p.takeover_command(input), 1.0);
  p.hold(std::nan(""), true);  // a broken device commands 0, never NaN
  EXPECT_DOUBLE_EQ(p.takeover_command(input), 0.0);
  p.hold(-0.5, true);
  std::this_thread::sleep_for(std::chrono::duration<double>(PersonAtKeys::kHoldExpiry_s + 0.05));
  EXPECT_FALSE(p.taken_over()) << "a device silent for the expiry still holds the takeover";
  EXPECT_DOUBLE_EQ(p.held_command(), 0.0);
  // a new flight starts without the takeover until the device says so again
  p.hold(-0.5, true);
  p.begin_flight();
  EXPECT_FALSE(p.taken_over());
  p.request_emergency();
  EXPECT_TRUE(p.emergency_requested());
}

TEST(PersonPilot, FliesTheHeldCommandOrTheArrowsWithoutATakeover) {
  PersonAtKeys p;
  const Observation obs;
  const PilotInput input{obs, {}, 0.0};
  {
    PersonPilot pilot(p);
    EXPECT_EQ(pilot.name(), "human");
    const Key left[] = {Key::left, Key::left};
    p.on_keys(left, 0.0);  // while demonstrating, the arrows steer without a takeover
    EXPECT_NEAR(pilot.decide(input), 2 * PersonAtKeys::kRampPerKey, 1e-12);
    p.hold(-0.7, false);  // the page reports: its command flies
    EXPECT_DOUBLE_EQ(pilot.decide(input), -0.7);
  }
  const Key left[] = {Key::left};
  p.on_keys(left, 1.0);  // no demonstration any more: arrows need the takeover again
  EXPECT_NEAR(p.command(), 2 * PersonAtKeys::kRampPerKey, 1e-12);
}

TEST(TerminalKeys, ReadsWhatArrivesOnAPipeWithoutBlocking) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  {
    TerminalKeys keys(fds[0]);
    std::vector<Key> out;
    keys.poll(out);  // nothing there: returns at once
    EXPECT_TRUE(out.empty());
    const std::string bytes = "t\x1b[C";
    ASSERT_EQ(::write(fds[1], bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
    keys.poll(out);
    EXPECT_EQ(out, (std::vector<Key>{Key::takeover, Key::right}));
  }
  ::close(fds[0]);
  ::close(fds[1]);
}

}  // namespace
}  // namespace forestpilot::drivers
