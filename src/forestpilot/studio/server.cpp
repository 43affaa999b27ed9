#include "forestpilot/studio/server.hpp"

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "forestpilot/core/error.hpp"
#include "forestpilot/studio/web_assets.hpp"

namespace forestpilot::studio {

using nlohmann::json;

Validity StudioOptions::is_valid() const {
  if (host.empty())
    return Invalid{"host", "must not be empty (127.0.0.1 serves this machine only)"};
  if (port < 0 || port > 65535) return Invalid{"port", "must be in 0..65535 (0: any free port)"};
  if (labeller.empty()) return Invalid{"labeller", "must not be empty (--labeller NAME)"};
  if (source.empty()) return Invalid{"source", "must not be empty (the label source written)"};
  if (slowdown < 1 || slowdown > 5)
    return Invalid{"slowdown", "must be 1 to 5 (3: a third of real time)"};
  return {};
}

bool is_loopback(const std::string& host) {
  return host == "127.0.0.1" || host == "::1" || host == "localhost";
}

namespace {

std::string random_token() {
  std::random_device device;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 32; ++i) t += kHex[device() % 16];
  return t;
}

// Compares without stopping at the first difference (no timing hint about the token).
bool same_token(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

void send_json(httplib::Response& res, const json& body, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(body.dump(), "application/json");
}

void send_error(httplib::Response& res, int status, const std::string& message) {
  send_json(res, json{{"error", message}}, status);
}

json optional_json(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}

// "host:port" without the port: the Host header's name.
std::string host_name(const std::string& host_header) {
  if (!host_header.empty() && host_header.front() == '[') {
    const auto end = host_header.find(']');
    return end == std::string::npos ? host_header : host_header.substr(1, end - 1);
  }
  return host_header.substr(0, host_header.find(':'));
}

constexpr const char* kTokenCookie = "forestpilot_token";

// The token cookie's value in a Cookie header ("a=1; forestpilot_token=T"); empty when absent.
std::string cookie_token(const std::string& header) {
  const std::string key = std::string(kTokenCookie) + "=";
  std::size_t at = 0;
  while (at < header.size()) {
    while (at < header.size() && (header[at] == ' ' || header[at] == ';')) ++at;
    const std::size_t end = std::min(header.find(';', at), header.size());
    if (header.compare(at, key.size(), key) == 0)
      return header.substr(at + key.size(), end - at - key.size());
    at = end;
  }
  return {};
}

}  // namespace

struct StudioServer::Impl {
  StudioOptions options;
  httplib::Server http;
  std::thread thread;
  std::atomic<bool> listening_ended{false};
  int port = 0;
  mutable std::mutex mutex;
  std::map<int, std::shared_ptr<RelabelRecording>> recordings;  // ids are never reused
  int next_id = 0;
  LiveView* live = nullptr;

  std::shared_ptr<RelabelRecording> recording(int id) const {
    std::lock_guard lock(mutex);
    const auto it = recordings.find(id);
    return it == recordings.end() ? nullptr : it->second;
  }

  // The recording of a route's first capture, or a 404 sent.
  std::shared_ptr<RelabelRecording> recording_of(const httplib::Request& req,
                                                 httplib::Response& res) const {
    auto r = recording(std::stoi(req.matches[1]));
    if (!r)
      send_error(res, 404,
                 "no recording " + std::string(req.matches[1]) + "; GET /api/session lists them");
    return r;
  }

  bool authorized(const httplib::Request& req, httplib::Response& res) const {
    if (options.token.empty()) {
      // loopback without a token: refuse pages of other sites that resolve to this machine
      const std::string host = host_name(req.get_header_value("Host"));
      if (!host.empty() && !is_loopback(host)) {
        send_error(res, 403,
                   "this studio serves 127.0.0.1 only; open http://127.0.0.1:" +
                       std::to_string(port) + "/");
        return false;
      }
      return true;
    }
    const bool in_query = req.has_param("token");
    std::string given =
        in_query ? req.get_param_value("token") : req.get_header_value("X-Forestpilot-Token");
    if (given.empty()) given = cookie_token(req.get_header_value("Cookie"));
    if (same_token(given, options.token)) {
      // the page's own files (studio.js, studio.css) are fetched without the query: a cookie
      // carries the token for them, sent to this server only
      if (in_query)
        res.set_header("Set-Cookie", std::string(kTokenCookie) + "=" + options.token +
                                         "; Path=/; HttpOnly; SameSite=Strict");
      return true;
    }
    send_error(res, 403,
               given.empty() ? "this studio needs its token: open the address it printed "
                               "(with ?token=...)"
                             : "wrong token: open the address the studio printed");
    return false;
  }

  json session_json() const {
    json recs = json::array();
    std::lock_guard lock(mutex);
    for (const auto& [id, r] : recordings)
      recs.push_back({{"id", id},
                      {"name", r->name()},
                      {"frames", r->frames()},
                      {"labelled", r->labelled()},
                      {"control_period_s", r->control_period_s()},
                      {"width", r->width()},
                      {"height", r->height()}});
    return {{"labeller", options.labeller},
            {"source", options.source},
            {"slowdown", options.slowdown},
            {"live", live != nullptr},
            {"recordings", recs}};
  }

  // The routes, one per line; every request passes the security of guard_requests() first.
  void routes() {
    guard_requests();
    serve_assets();
    http.Get("/api/session", handler(&Impl::get_session));
    http.Get(R"(/api/recordings/(\d+)/frames)", handler(&Impl::get_frames));
    http.Get(R"(/api/recordings/(\d+)/images/(\d+))", handler(&Impl::get_image));
    http.Post(R"(/api/recordings/(\d+)/labels)", handler(&Impl::post_labels));
    http.Get("/api/live/frame", handler(&Impl::get_live_frame));
    http.Post("/api/live/input", handler(&Impl::post_live_input));
    answer_errors();
  }

  // A route's handler from one of the member functions below.
  using Route = void (Impl::*)(const httplib::Request&, httplib::Response&);
  httplib::Server::Handler handler(Route route) {
    return [this, route](const httplib::Request& req, httplib::Response& res) {
      (this->*route)(req, res);
    };
  }

  // The socket options, and the checks before any route: nosniff, then the Host or the token.
  void guard_requests() {
    // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, which lets a second studio bind the
    // same port and take half of the page's requests
    http.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
    });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      res.set_header("X-Content-Type-Options", "nosniff");
      return authorized(req, res) ? httplib::Server::HandlerResponse::Unhandled
                                  : httplib::Server::HandlerResponse::Handled;
    });
  }

  // The page's files, compiled in; "/" is index.html.
  void serve_assets() {
    for (const WebAsset& asset : web_assets()) {
      auto serve = [asset](const httplib::Request&, httplib::Response& res) {
        res.set_header("Cache-Control", "no-cache");
        res.set_content(asset.body.data(), asset.body.size(),
                        std::string(asset.content_type).c_str());
      };
      http.Get(std::string(asset.path), serve);
      if (asset.path == "/index.html") http.Get("/", serve);
    }
  }

  // GET /api/session: the labeller, the label source and the recordings.
  void get_session(const httplib::Request&, httplib::Response& res) {
    send_json(res, session_json());
  }

  // GET /api/recordings/ID/frames: every frame's key, time, commands, label and whether it has
  // an image.
  void get_frames(const httplib::Request& req, httplib::Response& res) {
    const auto r = recording_of(req, res);
    if (!r) return;
    json frames = json::array();
    for (const FrameView& v : r->views())
      frames.push_back({{"segment", v.key.segment_id},
                        {"frame", v.key.frame_index},
                        {"t", v.time_s},
                        {"command", v.command},
                        {"policy", optional_json(v.policy_command)},
                        {"label", optional_json(v.label)},
                        {"intervention", v.intervention},
                        {"image", v.has_image}});
    send_json(res, json{{"frames", frames}});
  }

  // GET /api/recordings/ID/images/I: frame I's image as recorded (PNG or JPEG).
  void get_image(const httplib::Request& req, httplib::Response& res) {
    const auto r = recording_of(req, res);
    if (!r) return;
    const auto i = std::stoll(req.matches[2]);
    if (i >= r->frames())
      return send_error(res, 404, "no frame " + std::to_string(i) + " in " + r->name());
    const EncodedImage image = r->image(static_cast<std::size_t>(i));
    if (image.data.empty())
      return send_error(res, 404,
                        "frame " + std::to_string(i) + " of " + r->name() +
                            " has no image (record with --frames jpeg to relabel)");
    res.set_header("Cache-Control", "private, max-age=3600");
    res.set_content(reinterpret_cast<const char*>(image.data.data()), image.data.size(),
                    image.encoding == "png" ? "image/png" : "image/jpeg");
  }

  // POST /api/recordings/ID/labels {"labels": [[i, value], ...]}: the person's labels, written.
  void post_labels(const httplib::Request& req, httplib::Response& res) {
    const auto r = recording_of(req, res);
    if (!r) return;
    std::vector<std::pair<std::int64_t, double>> labels;
    try {
      const json body = json::parse(req.body);
      for (const auto& l : body.at("labels")) {
        if (!l.is_array() || l.size() != 2 || !l[0].is_number_integer() || !l[1].is_number())
          throw Error("each label is [frame index, value]");
        labels.emplace_back(l[0].get<std::int64_t>(), l[1].get<double>());
      }
    } catch (const std::exception& e) {
      return send_error(
          res, 400, std::string("the body must be {\"labels\": [[i, value], ...]}: ") + e.what());
    }
    try {
      const std::int64_t labelled = r->write(labels);
      send_json(res, json{{"written", labels.size()}, {"labelled", labelled}});
    } catch (const Error& e) {
      send_error(res, 400, e.what());
    }
  }

  // The flight shown live, or null.
  LiveView* live_view() const {
    std::lock_guard lock(mutex);
    return live;
  }

  // GET /api/live/frame?after=N: the next step after N as a JPEG, its state in a header; 204
  // when none came within a second.
  void get_live_frame(const httplib::Request& req, httplib::Response& res) {
    LiveView* view = live_view();
    if (!view) return send_error(res, 404, "no flight is shown live in this session");
    std::int64_t after = -1;
    if (req.has_param("after")) {
      try {
        after = std::stoll(req.get_param_value("after"));
      } catch (const std::exception&) {
        return send_error(res, 400, "after must be a step number");
      }
    }
    const auto step = view->wait_newer(after, 1.0);
    if (!step) {
      res.status = 204;
      res.set_header("Cache-Control", "no-store");
      return;
    }
    res.set_header("X-Forestpilot-Step", step->json);
    res.set_header("Cache-Control", "no-store");
    res.set_content(reinterpret_cast<const char*>(step->jpeg.data()), step->jpeg.size(),
                    "image/jpeg");
  }

  // POST /api/live/input {"command": x, "takeover": bool, "emergency": bool, "land": bool}: the
  // person's input to the live flight.
  void post_live_input(const httplib::Request& req, httplib::Response& res) {
    LiveView* view = live_view();
    if (!view) return send_error(res, 404, "no flight is shown live in this session");
    try {
      const json body = json::parse(req.body);
      const double command = body.value("command", 0.0);
      if (!std::isfinite(command)) throw Error("command must be a finite number");
      const bool takeover = view->input(command, body.value("takeover", false),
                                        body.value("emergency", false), body.value("land", false));
      send_json(res, json{{"takeover", takeover}});
    } catch (const std::exception& e) {
      send_error(
          res, 400,
          std::string("the body must be {\"command\": x, \"takeover\": bool, ...}: ") + e.what());
    }
  }

  // Unknown pages and exceptions of a route answered as JSON errors.
  void answer_errors() {
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (res.body.empty())
        send_error(res, res.status, "no such page: " + req.path + " (the studio serves /)");
    });
    http.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr e) {
          std::string what = "unknown error";
          try {
            std::rethrow_exception(e);
          } catch (const std::exception& x) {
            what = x.what();
          } catch (...) {
          }
          send_error(res, 500, what);
        });
  }
};

StudioServer::StudioServer(StudioOptions options) : impl_(std::make_unique<Impl>()) {
  if (const Validity v = options.is_valid(); !v) throw Error("studio: " + v.message());
  if (options.token.empty() && !is_loopback(options.host)) options.token = random_token();
  impl_->options = std::move(options);
  impl_->routes();
}

StudioServer::~StudioServer() {
  stop();
}

int StudioServer::add_recording(const std::string& path) {
  auto r = std::make_shared<RelabelRecording>(path, impl_->options.source, impl_->options.labeller);
  std::lock_guard lock(impl_->mutex);
  const int id = impl_->next_id++;
  impl_->recordings[id] = std::move(r);
  return id;
}

void StudioServer::clear_recordings() {
  std::lock_guard lock(impl_->mutex);
  impl_->recordings.clear();
}

std::int64_t StudioServer::labelled(int id) const {
  const auto r = impl_->recording(id);
  return r ? r->labelled() : 0;
}

std::int64_t StudioServer::frames(int id) const {
  const auto r = impl_->recording(id);
  return r ? r->frames() : 0;
}

void StudioServer::set_live(LiveView* live) {
  std::lock_guard lock(impl_->mutex);
  impl_->live = live;
}

void StudioServer::start() {
  if (impl_->thread.joinable()) return;
  const auto& o = impl_->options;
  const std::string where = o.host + ":" + std::to_string(o.port);
  if (o.port == 0) {
    impl_->port = impl_->http.bind_to_any_port(o.host);
    if (impl_->port <= 0)
      throw Error("studio: cannot listen on " + o.host + " (no such address here?)");
  } else {
    if (!impl_->http.bind_to_port(o.host, o.port))
      throw Error("studio: cannot listen on " + where +
                  " (in use, or no such address here); choose another with --studio-port, or 0 "
                  "for any free port");
    impl_->port = o.port;
  }
  impl_->listening_ended = false;
  impl_->thread = std::thread([this] {
    impl_->http.listen_after_bind();
    impl_->listening_ended = true;
  });
  // httplib's stop() does nothing before the listening loop has started: wait for it, so a stop
  // right after start() is never lost (and the destructor never waits on a server left running)
  while (!impl_->http.is_running() && !impl_->listening_ended)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

void StudioServer::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->http.stop();
  impl_->thread.join();
}

int StudioServer::port() const {
  return impl_->port;
}

const std::string& StudioServer::token() const {
  return impl_->options.token;
}

std::string StudioServer::url() const {
  const std::string& host = impl_->options.host;
  const std::string shown = host.find(':') != std::string::npos ? "[" + host + "]" : host;
  std::string u = "http://" + shown + ":" + std::to_string(impl_->port) + "/";
  if (!impl_->options.token.empty()) u += "?token=" + impl_->options.token;
  return u;
}

}  // namespace forestpilot::studio
