#include "forestpilot/drivers/vehicle_url.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string_view>

#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/drone_kind.hpp"

namespace forestpilot::drivers {

namespace {

// "; e.g. ardrone2://192.168.1.1, tello://192.168.10.1 or tello://127.0.0.1:9000?state=9001&..."
// from the registered kinds
std::string example() {
  const auto kinds = drone_kinds();
  std::string s = "; e.g. ";
  for (const DroneKind* k : kinds) s += k->scheme + "://" + k->default_host + ", ";
  if (kinds.empty()) return s + "SCHEME://HOST";
  s.resize(s.size() - 2);
  return s + " or " + kinds.back()->scheme + "://127.0.0.1:9000?state=9001&video=9002&truth=9003";
}

int parse_port(std::string_view text, const std::string& url, std::string_view what) {
  int port = 0;
  const auto* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, port);
  if (text.empty() || r.ec != std::errc() || r.ptr != end || port < 1 || port > 65535)
    throw Error("--vehicle " + url + ": " + std::string(what) + " '" + std::string(text) +
                "' is not a port in 1-65535" + example());
  return port;
}

// A number in (lo, hi) (hi inclusive when `hi_inclusive`), or Error naming the key and `range`.
double parse_number(std::string_view value, const std::string& url, std::string_view key, double lo,
                    double hi, bool hi_inclusive, std::string_view range) {
  const std::string v(value);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x > lo && (hi_inclusive ? x <= hi : x < hi)))
    throw Error("--vehicle " + url + ": " + std::string(key) + " '" + v + "' is not " +
                std::string(range));
  return x;
}

// One KEY=VALUE of the query into `u`.
void parse_query_item(std::string_view item, const std::string& url, VehicleUrl& u) {
  const auto eq = item.find('=');
  if (eq == std::string_view::npos)
    throw Error("--vehicle " + url + ": '" + std::string(item) + "' is not KEY=VALUE" + example());
  const std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
  if (key == "state")
    u.state_port = parse_port(value, url, "state");
  else if (key == "video")
    u.video_port = parse_port(value, url, "video");
  else if (key == "truth")
    u.truth_port = parse_port(value, url, "truth");
  else if (key == "hfov")
    u.hfov_deg = parse_number(value, url, key, 0, 360, false, "an angle in (0, 360) deg");
  else if (key == "rate")
    u.rate_hz = parse_number(value, url, key, 0, 1000, true, "a frame rate in (0, 1000] Hz");
  else
    throw Error("--vehicle " + url + ": unknown key '" + std::string(key) +
                "'; the keys are state, video, truth, hfov and rate");
}

}  // namespace

VehicleUrl default_ports(const DroneKind& kind) {
  VehicleUrl u;
  u.scheme = kind.scheme;
  u.host = kind.default_host;
  u.command_port = kind.command_port;
  u.state_port = kind.state_port;
  u.video_port = kind.video_port;
  return u;
}

bool is_drone_url(const std::string& text) {
  return text.find("://") != std::string::npos;
}

VehicleUrl parse_vehicle_url(const std::string& text) {
  // the scheme: a registered kind, whose documented ports are the defaults
  const auto sep = text.find("://");
  if (sep == std::string::npos)
    throw Error("--vehicle " + text + ": not a drone address; use sim" + example());
  const std::string scheme = text.substr(0, sep);
  const DroneKind* kind = find_drone_kind(scheme);
  if (!kind)
    throw Error("--vehicle " + text + ": unknown drone '" + scheme + "'; use " +
                drone_scheme_list() + example());
  VehicleUrl u = default_ports(*kind);

  // HOST[:COMMAND_PORT]
  std::string_view rest(text);
  rest.remove_prefix(sep + 3);
  std::string_view query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    u.command_port = parse_port(rest.substr(colon + 1), text, "command port");
    rest = rest.substr(0, colon);
  }
  if (rest.empty()) throw Error("--vehicle " + text + ": no host" + example());
  u.host = std::string(rest);

  // ?KEY=VALUE&...
  while (!query.empty()) {
    const auto amp = query.find('&');
    parse_query_item(query.substr(0, amp), text, u);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
  }
  return u;
}

std::string VehicleUrl::str() const {
  std::string s = scheme + "://" + host + ":" + std::to_string(command_port) +
                  "?state=" + std::to_string(state_port) + "&video=" + std::to_string(video_port);
  if (truth_port > 0) s += "&truth=" + std::to_string(truth_port);
  auto number = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", v);
    return std::string(buf);
  };
  if (hfov_deg > 0) s += "&hfov=" + number(hfov_deg);
  if (rate_hz > 0) s += "&rate=" + number(rate_hz);
  return s;
}

}  // namespace forestpilot::drivers
