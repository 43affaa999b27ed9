// Tests src/forestpilot/studio/server.cpp over HTTP on loopback: the page, the relabelling API,
// the token, the live view and the person's input (docs/studio-api.md).
#include "forestpilot/studio/server.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "../dagger/test_worlds.hpp"
#include "forestpilot/core/error.hpp"
#include "studio_fixtures.hpp"

// after Eigen (through test_worlds.hpp): httplib.h brings resolv.h, whose _res macro breaks
// Eigen's headers
#include <httplib.h>

namespace forestpilot::studio {
namespace {

using nlohmann::json;
using testing::TempDir;

StudioOptions any_port(const std::string& host = "127.0.0.1") {
  StudioOptions o;
  o.host = host;
  o.port = 0;
  o.labeller = "alice";
  return o;
}

json body_of(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no response";
  return r ? json::parse(r->body) : json();
}

TEST(StudioServer, ServesThePageAndTheRecordingsFrames) {
  TempDir dir("studio_server");
  const std::string db = dir.path("iteration-2.db");
  testing::write_studio_recording(db, 1, 12);
  StudioServer server(any_port());
  EXPECT_EQ(server.add_recording(db), 0);
  server.start();
  ASSERT_GT(server.port(), 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/");
  EXPECT_TRUE(server.token().empty());
  httplib::Client client("127.0.0.1", server.port());

  const auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->get_header_value("Content-Type").find("text/html"), std::string::npos);
  EXPECT_NE(page->body.find("studio.js"), std::string::npos);
  const auto script = client.Get("/studio.js");
  ASSERT_TRUE(script);
  EXPECT_EQ(script->status, 200);
  EXPECT_GT(script->body.size(), 1000u);

  const json session = body_of(client.Get("/api/session"));
  EXPECT_EQ(session["labeller"], "alice");
  EXPECT_EQ(session["source"], "human");
  EXPECT_EQ(session["slowdown"], 3);
  EXPECT_EQ(session["live"], false);
  ASSERT_EQ(session["recordings"].size(), 1u);
  EXPECT_EQ(session["recordings"][0]["name"], "iteration-2.db");
  EXPECT_EQ(session["recordings"][0]["frames"], 12);
  EXPECT_EQ(session["recordings"][0]["width"], 64);

  const json frames = body_of(client.Get("/api/recordings/0/frames"));
  ASSERT_EQ(frames["frames"].size(), 12u);
  EXPECT_EQ(frames["frames"][5]["frame"], 5);
  EXPECT_DOUBLE_EQ(frames["frames"][5]["command"].get<double>(), -0.5);
  EXPECT_TRUE(frames["frames"][5]["label"].is_null());

  const auto image = client.Get("/api/recordings/0/images/7");
  ASSERT_TRUE(image);
  EXPECT_EQ(image->status, 200);
  EXPECT_EQ(image->get_header_value("Content-Type"), "image/jpeg");
  const cv::Mat decoded = cv::imdecode(
      std::vector<unsigned char>(image->body.begin(), image->body.end()), cv::IMREAD_COLOR);
  EXPECT_EQ(decoded.cols, 64);
  EXPECT_EQ(client.Get("/api/recordings/0/images/12")->status, 404);
  EXPECT_EQ(client.Get("/api/recordings/3/frames")->status, 404);
  const auto missing = client.Get("/nothing-here");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(body_of(missing)["error"].get<std::string>().find("/nothing-here"), std::string::npos);
}

TEST(StudioServer, WritesPostedLabelsAndRefusesBadOnes) {
  TempDir dir("studio_labels");
  const std::string db = dir.path("flight.db");
  testing::write_studio_recording(db, 2, 5);
  StudioServer server(any_port());
  const int id = server.add_recording(db);
  server.start();
  httplib::Client client("127.0.0.1", server.port());
  const std::string path = "/api/recordings/" + std::to_string(id) + "/labels";

  const auto ok =
      client.Post(path, R"({"labels": [[0, 0.5], [6, -1], [9, 0.25]]})", "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  EXPECT_EQ(body_of(ok)["written"], 3);
  EXPECT_EQ(body_of(ok)["labelled"], 3);
  EXPECT_EQ(server.labelled(id), 3);

  for (const char* bad : {R"({"labels": [[0, 2.0]]})", R"({"labels": [[10, 0.0]]})",
                          R"({"labels": [[0.5, 0.0]]})", R"({"labels": 3})", "not json"}) {
    const auto r = client.Post(path, bad, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << bad;
    EXPECT_TRUE(body_of(r).contains("error")) << bad;
  }
  EXPECT_EQ(server.labelled(id), 3);  // nothing of the bad batches was written
  const json frames = body_of(client.Get("/api/recordings/0/frames"));
  EXPECT_DOUBLE_EQ(frames["frames"][6]["label"].get<double>(), -1.0);  // segment 2, frame 1
  EXPECT_TRUE(frames["frames"][7]["label"].is_null());
  // stored with the labeller's name
  SampleFilter f;
  f.label_source = "human";
  EXPECT_EQ(RecordingReader(db).for_each_sample(f, [](const Sample&) {}), 3);
}

TEST(StudioServer, BoundBeyondLoopbackRefusesEveryRequestWithoutTheToken) {
  TempDir dir("studio_token");
  const std::string db = dir.path("flight.db");
  testing::write_studio_recording(db, 1, 3);
  StudioServer server(any_port("0.0.0.0"));
  server.add_recording(db);
  server.start();
  const std::string token = server.token();
  ASSERT_EQ(token.size(), 32u);
  EXPECT_NE(server.url().find("?token=" + token), std::string::npos);
  httplib::Client client("127.0.0.1", server.port());
  for (const char* path : {"/", "/studio.js", "/api/session", "/api/recordings/0/frames",
                           "/api/recordings/0/images/0"}) {
    const auto r = client.Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 403) << path;
    const auto wrong = client.Get(std::string(path) + "?token=0123");
    EXPECT_EQ(wrong->status, 403) << path;
    const auto right = client.Get(std::string(path) + "?token=" + token);
    EXPECT_EQ(right->status, 200) << path;
  }
  const auto post =
      client.Post("/api/recordings/0/labels", R"({"labels": [[0, 0.1]]})", "application/json");
  EXPECT_EQ(post->status, 403);
  EXPECT_EQ(server.labelled(0), 0);
  const auto header = client.Get("/api/session", httplib::Headers{{"X-Forestpilot-Token", token}});
  EXPECT_EQ(header->status, 200);
  // the page's address sets a cookie that carries the token for its script and style
  const auto page = client.Get("/?token=" + token);
  const std::string cookie = page->get_header_value("Set-Cookie");
  EXPECT_EQ(cookie.rfind("forestpilot_token=" + token + ";", 0), 0u) << cookie;
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
  const auto script =
      client.Get("/studio.js", httplib::Headers{{"Cookie", "a=1; forestpilot_token=" + token}});
  EXPECT_EQ(script->status, 200);
  EXPECT_EQ(client.Get("/studio.js", httplib::Headers{{"Cookie", "forestpilot_token=bad"}})->status,
            403);
}

TEST(StudioServer, OnLoopbackRefusesRequestsNamingAnotherHost) {
  StudioServer server(any_port());
  server.start();
  httplib::Client client("127.0.0.1", server.port());
  EXPECT_EQ(client.Get("/api/session")->status, 200);
  // a page of another site whose name resolves to this machine (DNS rebinding)
  EXPECT_EQ(client.Get("/api/session", httplib::Headers{{"Host", "evil.example:80"}})->status, 403);
}

TEST(StudioServer, RefusesInvalidOptionsAndAPortInUse) {
  StudioOptions o = any_port();
  o.slowdown = 6;
  EXPECT_THROW(StudioServer{o}, Error);
  o = any_port();
  o.labeller = "";
  EXPECT_THROW(StudioServer{o}, Error);
  StudioServer first(any_port());
  first.start();
  StudioOptions same = any_port();
  same.port = first.port();
  StudioServer second(same);
  try {
    second.start();
    ADD_FAILURE() << "bound a port in use";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(first.port())), std::string::npos);
  }
}

// One control step as fly() reports it, with a grey frame.
struct FakeStep {
  cv::Mat frame = cv::Mat(48, 64, CV_8UC3, cv::Scalar(80, 80, 80));
  Observation obs;
  FakeStep(double t) {
    obs.time_s = t;
    obs.frame = frame;
  }
  FlightStep step(double policy, double command, bool intervention) const {
    return FlightStep{.step = 0,
                      .observation = obs,
                      .features = {},
                      .command = command,
                      .pilot_command = policy,
                      .label = std::nullopt,
                      .self_labelled = false,
                      .intervention = intervention,
                      .mixed = false,
                      .stalled = false,
                      .truth = nullptr};
  }
};

TEST(StudioServer, LiveViewLongPollsStepsAndTakesThePersonsInput) {
  drivers::PersonAtKeys person;
  LiveView live(&person);
  StudioServer server(any_port());
  server.set_live(&live);
  server.start();
  httplib::Client client("127.0.0.1", server.port());
  client.set_read_timeout(5, 0);

  // nothing yet: the poll waits and says so with 204
  live.begin_flight("iteration 2, flight 1 of 1", "policy-1");
  const auto first = client.Get("/api/live/frame?after=-1");
  ASSERT_TRUE(first);
  const json begun = json::parse(first->get_header_value("X-Forestpilot-Step"));
  EXPECT_EQ(begun["flying"], true);
  EXPECT_EQ(begun["pilot"], "policy-1");
  const std::int64_t seq = begun["seq"];
  const auto idle_start = std::chrono::steady_clock::now();
  const auto idle = client.Get("/api/live/frame?after=" + std::to_string(seq));
  EXPECT_EQ(idle->status, 204);
  EXPECT_GT(std::chrono::steady_clock::now() - idle_start, std::chrono::milliseconds(900));

  // a step arriving while the page waits is returned at once, with its frame
  std::thread flight([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    FakeStep s(4.2);
    live.on_step(s.step(-0.3, -0.3, false));
  });
  const auto got = client.Get("/api/live/frame?after=" + std::to_string(seq));
  flight.join();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(got->get_header_value("Content-Type"), "image/jpeg");
  const json step = json::parse(got->get_header_value("X-Forestpilot-Step"));
  EXPECT_EQ(step["seq"], seq + 1);
  EXPECT_DOUBLE_EQ(step["t"].get<double>(), 4.2);
  EXPECT_DOUBLE_EQ(step["policy"].get<double>(), -0.3);
  const cv::Mat frame = cv::imdecode(std::vector<unsigned char>(got->body.begin(), got->body.end()),
                                     cv::IMREAD_COLOR);
  EXPECT_EQ(frame.cols, 64);

  // the person's input: a held takeover with their command, released when the page goes quiet
  const auto held =
      client.Post("/api/live/input", R"({"command": 0.4, "takeover": true})", "application/json");
  ASSERT_TRUE(held);
  EXPECT_EQ(body_of(held)["takeover"], true);
  EXPECT_TRUE(person.taken_over());
  EXPECT_DOUBLE_EQ(person.command(), 0.4);
  EXPECT_FALSE(live.done());
  std::this_thread::sleep_for(
      std::chrono::duration<double>(drivers::PersonAtKeys::kHoldExpiry_s + 0.1));
  EXPECT_FALSE(person.taken_over()) << "a page gone quiet still holds the takeover";
  EXPECT_EQ(client.Post("/api/live/input", R"({"command": "left"})", "application/json")->status,
            400);
  // land and emergency latch and end the flight shown
  client.Post("/api/live/input", R"({"command": 0, "land": true})", "application/json");
  EXPECT_TRUE(person.land_requested());
  EXPECT_TRUE(live.done());
  client.Post("/api/live/input", R"({"command": 0, "emergency": true})", "application/json");
  EXPECT_TRUE(person.emergency_requested());
  live.end_flight();
}

TEST(StudioServer, StopsRightAfterItStarts) {
  // a stop before httplib's listening loop has begun used to be lost: the destructor then waited
  // forever on a server still listening
  for (int i = 0; i < 50; ++i) {
    StudioServer server(any_port());
    server.start();
  }
  SUCCEED();
}

TEST(StudioServer, LiveCallsWithoutAFlightSay404) {
  StudioServer server(any_port());
  server.start();
  httplib::Client client("127.0.0.1", server.port());
  EXPECT_EQ(client.Get("/api/live/frame")->status, 404);
  EXPECT_EQ(client.Post("/api/live/input", "{}", "application/json")->status, 404);
}

}  // namespace
}  // namespace forestpilot::studio
