// The pieces of the drivers' addresses (--vehicle in vehicle_url.hpp, --camera in
// camera_source.hpp): a port, a number within a range, the KEY=VALUE items of a query. Each
// throws forestpilot::Error starting with `context` ("--vehicle tello://x:0"), naming the piece
// and what it must be, and ending with `hint` (an example of a valid address).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace forestpilot::drivers {

// A port in 1-65535; `what` names it ("command port").
int parse_url_port(std::string_view text, std::string_view what, const std::string& context,
                   const std::string& hint);

// A number in (lo, hi), or (lo, hi] when `hi_inclusive`; `range` says so in words ("an angle in
// (0, 360) deg").
double parse_url_number(std::string_view value, std::string_view key, double lo, double hi,
                        bool hi_inclusive, std::string_view range, const std::string& context);

// A whole number in [lo, hi]; `what` says what it is in words ("a width in pixels").
int parse_url_int(std::string_view value, std::string_view key, int lo, int hi,
                  std::string_view what, const std::string& context);

// "a=1&b=2" as {{"a", "1"}, {"b", "2"}}; empty for an empty query.
std::vector<std::pair<std::string_view, std::string_view>> url_query_items(
    std::string_view query, const std::string& context, const std::string& hint);

}  // namespace forestpilot::drivers
