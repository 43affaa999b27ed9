// Reading report.md back (its markdown tables and sentences), and the 95% Poisson interval of a
// distance per failure computed from first principles, so that tests can check the report's
// numbers against their own computation.
#pragma once

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace forestpilot::testing {

// "| a | b c | d |" -> {"a", "b c", "d"}.
inline std::vector<std::string> table_cells(const std::string& line) {
  std::vector<std::string> out;
  std::size_t pos = line.find('|');
  while (pos != std::string::npos) {
    const std::size_t next = line.find('|', pos + 1);
    if (next == std::string::npos) break;
    std::string cell = line.substr(pos + 1, next - pos - 1);
    const auto first = cell.find_first_not_of(' ');
    const auto last = cell.find_last_not_of(' ');
    out.push_back(first == std::string::npos ? "" : cell.substr(first, last - first + 1));
    pos = next;
  }
  return out;
}

// The text from the line that starts with `heading` to the next heading ('#' at a line start) of
// any level; empty when there is no such line. `skip` headings that match are passed over first.
inline std::string report_section(const std::string& md, const std::string& heading, int skip = 0) {
  std::size_t at = std::string::npos, from = 0;
  for (int i = 0; i <= skip; ++i) {
    at = md.find("\n" + heading, from);
    if (at == std::string::npos) return {};
    from = at + 1;
  }
  const std::size_t end = md.find("\n#", at + 1);
  return md.substr(at + 1, end == std::string::npos ? std::string::npos : end - at - 1);
}

// The rows of the first markdown table in `section`, keyed by their first cell (the header row
// too; the |---| row is left out).
inline std::map<std::string, std::vector<std::string>> table_rows(const std::string& section) {
  std::map<std::string, std::vector<std::string>> rows;
  std::istringstream in(section);
  std::string line;
  bool in_table = false;
  while (std::getline(in, line)) {
    if (line.rfind("|", 0) != 0) {
      if (in_table) break;
      continue;
    }
    in_table = true;
    if (line.rfind("|---", 0) == 0) continue;
    const auto c = table_cells(line);
    if (!c.empty()) rows[c[0]] = c;
  }
  return rows;
}

// The p-quantile of a Gamma(k, 1) distribution (k >= 1), by bisection on its CDF in closed form:
// P(Gamma(k, 1) <= x) = P(Poisson(x) >= k) = 1 - sum_{i < k} e^-x x^i / i!. chi2(p; 2k) / 2.
inline double gamma_quantile(int k, double p) {
  auto cdf = [k](double x) {
    double term = std::exp(-x), sum = term;
    for (int i = 1; i < k; ++i) {
      term *= x / i;
      sum += term;
    }
    return 1.0 - sum;
  };
  double lo = 0.0, hi = k + 20.0 + 10.0 * std::sqrt(static_cast<double>(k));
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Distance per failure over `distance_m` with `failures` failures and its exact (Garwood) 95%
// interval, [D / q(k + 1, 0.975), D / q(k, 0.025)], +inf above without a failure.
struct PoissonInterval {
  double value_m, low_m, high_m;
  bool overlaps(const PoissonInterval& o) const { return low_m <= o.high_m && o.low_m <= high_m; }
};
inline PoissonInterval poisson_interval(double distance_m, int failures) {
  const double inf = std::numeric_limits<double>::infinity();
  return {failures > 0 ? distance_m / failures : inf,
          distance_m / gamma_quantile(failures + 1, 0.975),
          failures > 0 ? distance_m / gamma_quantile(failures, 0.025) : inf};
}

// A report cell of a distance per failure: "36.4 [26.0, 54.6]" or "none in 400 m [>= 108.4]".
struct IntervalCell {
  bool none = false;
  double value_m = 0.0, low_m = 0.0, high_m = 0.0;  // value and high: +inf when none
  double distance_m = 0.0;                          // when none
};
inline std::optional<IntervalCell> parse_interval_cell(const std::string& cell) {
  std::smatch m;
  IntervalCell c;
  if (std::regex_match(cell, m, std::regex(R"(none in ([0-9.]+) m \[>= ([0-9.]+)\])"))) {
    c.none = true;
    c.distance_m = std::stod(m[1]);
    c.low_m = std::stod(m[2]);
    c.value_m = c.high_m = std::numeric_limits<double>::infinity();
    return c;
  }
  if (std::regex_match(cell, m, std::regex(R"(([0-9.]+) \[([0-9.]+), ([0-9.]+)\])"))) {
    c.value_m = std::stod(m[1]);
    c.low_m = std::stod(m[2]);
    c.high_m = std::stod(m[3]);
    return c;
  }
  return std::nullopt;
}

// The sentence the report writes after a test-flight table for DAgger against `other`.
inline std::string ranking_sentence(const std::string& other, const PoissonInterval& dagger,
                                    const PoissonInterval& o) {
  if (dagger.overlaps(o))
    return "DAgger against " + other + ": the intervals overlap, this test does not rank them.";
  return "DAgger against " + other + ": " +
         (dagger.value_m > o.value_m ? "DAgger flies farther" : "DAgger flies less far") +
         ", the intervals do not overlap.";
}

}  // namespace forestpilot::testing
