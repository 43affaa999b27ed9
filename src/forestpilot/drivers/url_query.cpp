#include "forestpilot/drivers/url_query.hpp"

#include <charconv>
#include <cstdlib>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers {

int parse_url_port(std::string_view text, std::string_view what, const std::string& context,
                   const std::string& hint) {
  int port = 0;
  const auto* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, port);
  if (text.empty() || r.ec != std::errc() || r.ptr != end || port < 1 || port > 65535)
    throw Error(context + ": " + std::string(what) + " '" + std::string(text) +
                "' is not a port in 1-65535" + hint);
  return port;
}

double parse_url_number(std::string_view value, std::string_view key, double lo, double hi,
                        bool hi_inclusive, std::string_view range, const std::string& context) {
  const std::string v(value);
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !(x > lo && (hi_inclusive ? x <= hi : x < hi)))
    throw Error(context + ": " + std::string(key) + " '" + v + "' is not " + std::string(range));
  return x;
}

int parse_url_int(std::string_view value, std::string_view key, int lo, int hi,
                  std::string_view what, const std::string& context) {
  int x = 0;
  const auto* end = value.data() + value.size();
  const auto r = std::from_chars(value.data(), end, x);
  if (value.empty() || r.ec != std::errc() || r.ptr != end || x < lo || x > hi)
    throw Error(context + ": " + std::string(key) + " '" + std::string(value) + "' is not " +
                std::string(what) + " in " + std::to_string(lo) + "-" + std::to_string(hi));
  return x;
}

std::vector<std::pair<std::string_view, std::string_view>> url_query_items(
    std::string_view query, const std::string& context, const std::string& hint) {
  std::vector<std::pair<std::string_view, std::string_view>> items;
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos)
      throw Error(context + ": '" + std::string(item) + "' is not KEY=VALUE" + hint);
    items.emplace_back(item.substr(0, eq), item.substr(eq + 1));
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
  }
  return items;
}

}  // namespace forestpilot::drivers
