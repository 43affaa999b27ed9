// Tests apps/studio_command.cpp and the studio's options of fly and dagger: bad input is a
// one-line error naming the thing and the fix, with exit status 2; a studio serves until told to
// stop and reports the labels.
#include <gtest/gtest.h>

#include <filesystem>

#include "../dagger/test_worlds.hpp"
#include "command_runner.hpp"

namespace forestpilot {
namespace {

using testing::run_forestpilot;
using testing::TempDir;

void expect_error(const std::string& args, const std::string& says) {
  const auto r = run_forestpilot(args);
  EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(says), std::string::npos) << args << "\n" << r.output;
}

TEST(StudioCommand, ServesARecordingAndReportsItsLabels) {
  TempDir dir("studio_command");
  const std::string db = dir.path("flight.db");
  ASSERT_EQ(
      run_forestpilot("fly --world park --pilot expert --distance 2 --frames jpeg --out " + db)
          .exit_code,
      0);
  const auto r = run_forestpilot("studio " + db + " --port 0 --seconds 0.5 --labeller alice");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("studio: relabel 1 recording(s) at http://127.0.0.1:"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(db + ": 0 of "), std::string::npos) << r.output;
}

TEST(StudioCommand, RefusesBadInputWithTheFix) {
  TempDir dir("studio_command_bad");
  const std::string blind = dir.path("blind.db");
  ASSERT_EQ(
      run_forestpilot("fly --world park --pilot expert --distance 1 --out " + blind).exit_code, 0);
  expect_error("studio " + dir.path("missing.db") + " --port 0", "no such recording");
  expect_error("studio " + blind + " --port 0", "record the flight with --frames jpeg");
  expect_error("studio " + blind + " --port 0 --slowdown 9", "slowdown must be 1 to 5");
  expect_error("fly --world park --pilot human --distance 5 --out " + dir.path("a.db"),
               "--pilot human flies from the studio's page; add --studio");
  expect_error("fly --world park --pilot expert --studio --distance 5 --out " + dir.path("b.db"),
               "the person at the page is the expert");
  expect_error("dagger --world park --teacher robot --out " + dir.path("run"),
               "--teacher 'robot': use human (a person in the studio's page) or a registered "
               "teacher (expert)");
  EXPECT_FALSE(std::filesystem::exists(dir.path("run")));
}

}  // namespace
}  // namespace forestpilot
