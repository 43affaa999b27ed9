#include "forestpilot/drivers/vehicle_url.hpp"

#include <cmath>
#include <cstdio>
#include <string_view>

#include "forestpilot/core/error.hpp"
#include "forestpilot/drivers/drone_kind.hpp"
#include "forestpilot/drivers/serial_port.hpp"
#include "forestpilot/drivers/url_query.hpp"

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

int parse_baud(std::string_view value, const std::string& context) {
  const int baud = parse_url_int(value, "baud", 1, 10'000'000, "a baud rate", context);
  if (!is_standard_baud(baud))
    throw Error(context + ": baud " + std::string(value) + " is not one of " + standard_bauds());
  return baud;
}

// One KEY=VALUE of the query into `u`.
void parse_query_item(std::string_view key, std::string_view value, const std::string& url,
                      VehicleUrl& u) {
  const std::string context = "--vehicle " + url;
  if (key == "state" && !u.is_serial())
    u.state_port = parse_url_port(value, "state", context, example());
  else if (key == "video")
    u.video_port = parse_url_port(value, "video", context, example());
  else if (key == "truth")
    u.truth_port = parse_url_port(value, "truth", context, example());
  else if (key == "hfov")
    u.hfov_deg = parse_url_number(value, key, 0, 360, false, "an angle in (0, 360) deg", context);
  else if (key == "rate")
    u.rate_hz =
        parse_url_number(value, key, 0, 1000, true, "a frame rate in (0, 1000] Hz", context);
  else if (key == "baud" && u.is_serial())
    u.baud = parse_baud(value, context);
  else
    throw Error(context + ": unknown key '" + std::string(key) + "'; the keys are " +
                (u.is_serial() ? "baud, video, truth, hfov and rate"
                               : "state, video, truth, hfov and rate"));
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

// HOST[:COMMAND_PORT] into `u`.
void parse_host(std::string_view rest, const std::string& text, VehicleUrl& u) {
  if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    u.command_port =
        parse_url_port(rest.substr(colon + 1), "command port", "--vehicle " + text, example());
    rest = rest.substr(0, colon);
  }
  if (rest.empty()) throw Error("--vehicle " + text + ": no host" + example());
  u.host = std::string(rest);
}

// SCHEME+serial:///DEVICE into `u`, for a kind that flies over a serial line.
void parse_serial_device(std::string_view rest, const std::string& text, const DroneKind& kind,
                         VehicleUrl& u) {
  if (!kind.serial_line)
    throw Error("--vehicle " + text + ": the " + kind.title + " has no serial link; use " +
                kind.scheme + "://HOST");
  if (rest.empty() || rest.front() != '/')
    throw Error("--vehicle " + text + ": no serial device; e.g. " + kind.scheme +
                "+serial:///dev/ttyACM0?baud=921600");
  u.serial_device = std::string(rest);
  u.baud = kDefaultBaud;
}

VehicleUrl parse_vehicle_url(const std::string& text) {
  // the scheme: a registered kind, whose documented ports are the defaults; "+serial" after it
  // for its serial line
  const auto sep = text.find("://");
  if (sep == std::string::npos)
    throw Error("--vehicle " + text + ": not a drone address; use sim" + example());
  std::string scheme = text.substr(0, sep);
  const bool serial = scheme.size() > 7 && scheme.ends_with("+serial");
  if (serial) scheme.resize(scheme.size() - 7);
  const DroneKind* kind = find_drone_kind(scheme);
  if (!kind)
    throw Error("--vehicle " + text + ": unknown drone '" + scheme + "'; use " +
                drone_scheme_list() + example());
  VehicleUrl u = default_ports(*kind);

  std::string_view rest(text);
  rest.remove_prefix(sep + 3);
  std::string_view query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (serial)
    parse_serial_device(rest, text, *kind, u);
  else
    parse_host(rest, text, u);

  // ?KEY=VALUE&...
  for (const auto& [key, value] : url_query_items(query, "--vehicle " + text, example()))
    parse_query_item(key, value, text, u);
  return u;
}

std::string VehicleUrl::str() const {
  std::string s = is_serial()
                      ? scheme + "+serial://" + serial_device + "?baud=" + std::to_string(baud) +
                            "&video=" + std::to_string(video_port)
                      : scheme + "://" + host + ":" + std::to_string(command_port) +
                            "?state=" + std::to_string(state_port) +
                            "&video=" + std::to_string(video_port);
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
