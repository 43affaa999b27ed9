#include "forestpilot/eval/evaluate.hpp"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/dagger/lines.hpp"

namespace forestpilot {

namespace {

nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(std::isnan(v) ? "nan" : "inf");
}

nlohmann::json interval(const DistancePerFailure& d) {
  return nlohmann::json::array({number(d.low_m), number(d.high_m)});
}
}  // namespace

EvaluationOptions::EvaluationOptions() {
  rollout.safety_takeover = false;
  rollout.render_ids = true;
}

Validity EvaluationOptions::is_valid() const {
  if (!(distance_m > 0)) return Invalid{"distance_m", "must be positive"};
  if (seeds.empty()) return Invalid{"seeds", "must not be empty"};
  if (flights_per_seed < 1) return Invalid{"flights_per_seed", "must be at least 1"};
  if (threads < 1) return Invalid{"threads", "must be at least 1"};
  if (!rollout.render_ids) return Invalid{"rollout.render_ids", "must be on (visibility metrics)"};
  if (const Validity v = rollout.is_valid(); !v) return v.within("rollout");
  return {};
}

std::vector<RolloutSpec> test_flights(const sim::World& world, const EvaluationOptions& options) {
  std::vector<RolloutSpec> specs;
  std::int64_t id = 500001;
  for (std::uint64_t seed : options.seeds) {
    if (world.params().arena) {
      for (int s = 0; s < world.scenario_count(); ++s) {
        RolloutSpec spec;
        spec.flight_id = id++;
        spec.iteration = 0;
        spec.seed = derive_seed(seed, "test", static_cast<std::uint64_t>(s));
        spec.scenario = s;
        const auto& sc = world.scenario(s);
        spec.distance_m = std::hypot(sc.goal_x_m - sc.start_x_m, sc.goal_y_m - sc.start_y_m);
        spec.max_time_s = 2.0 * spec.distance_m / world.params().vehicle.forward_speed_mps + 5.0;
        specs.push_back(spec);
      }
      continue;
    }
    for (int k = 0; k < options.flights_per_seed; ++k) {
      RolloutSpec spec;
      spec.flight_id = id++;
      spec.iteration = 0;
      spec.seed = derive_seed(seed, "test", static_cast<std::uint64_t>(k));
      spec.start_y_m = start_line_y(
          LineArea::test, static_cast<std::int64_t>(seed * options.flights_per_seed + k), "test");
      spec.distance_m = options.distance_m / options.flights_per_seed;
      specs.push_back(spec);
    }
  }
  return specs;
}

namespace {

// What a rank sends rank 0 of its share of an evaluation's flights: each flight's result, metrics
// and failure types, with named fields.
constexpr const char* kShareFormat = "forestpilot-evaluation-share";
constexpr int kShareVersion = 1;

std::string share_message(const std::vector<FlightResult>& flights,
                          const std::vector<MetricsTotals>& per_flight,
                          const std::vector<std::vector<FailureType>>& types) {
  nlohmann::json mine = nlohmann::json::array();
  for (std::size_t i = 0; i < flights.size(); ++i) {
    nlohmann::json kinds = nlohmann::json::array();
    for (FailureType t : types[i]) kinds.push_back(to_string(t));
    mine.push_back({{"flight", forestpilot::to_json(flights[i])},
                    {"metrics", per_flight[i]},
                    {"failure_types", kinds}});
  }
  return nlohmann::json{{"format", kShareFormat}, {"version", kShareVersion}, {"flights", mine}}
      .dump();
}

// Appends the flights of one rank's share message (in flight order).
void read_share_message(const std::string& text, std::vector<FlightResult>& flights,
                        std::vector<MetricsTotals>& per_flight,
                        std::vector<std::vector<FailureType>>& types) {
  const nlohmann::json j = nlohmann::json::parse(text);
  if (!j.is_object() || j.value("format", "") != kShareFormat)
    throw Error("evaluation: a rank's flights are not a message of this forestpilot (format \"" +
                std::string(kShareFormat) + "\" expected); run every rank with the same build");
  const int version = j.value("version", 0);
  if (version != kShareVersion)
    throw Error("evaluation: a rank's flights are in version " + std::to_string(version) +
                " of their message, this forestpilot reads version " +
                std::to_string(kShareVersion) + "; run every rank with the same build");
  for (const auto& f : j.at("flights")) {
    flights.push_back(flight_result_from_json(f.at("flight")));
    per_flight.push_back(f.at("metrics").get<MetricsTotals>());
    types.emplace_back();
    for (const auto& t : f.at("failure_types"))
      types.back().push_back(failure_type_from_string(t.get<std::string>()));
  }
}

}  // namespace

EvaluationResult evaluate(const sim::World& world, const PilotFactory& pilot,
                          const std::string& name, const EvaluationOptions& options,
                          const ProgressFn& progress) {
  if (const Validity v = options.is_valid(); !v) throw Error("evaluation options: " + v.message());
  Stopwatch watch;
  const Team& team = options.team ? *options.team : solo_team();
  const std::vector<RolloutSpec> all_specs = test_flights(world, options);
  const auto [first, last] = team.share(static_cast<int>(all_specs.size()));
  std::vector<RolloutSpec> specs(all_specs.begin() + first, all_specs.begin() + last);
  const std::int64_t first_id = specs.empty() ? 0 : specs.front().flight_id;
  for (auto& s : specs) {
    s.pilot = pilot;
    s.pilot_name = name;
  }
  // one metrics observer per flight, owned here
  std::vector<std::unique_ptr<MetricsObserver>> observers(specs.size());
  std::mutex mutex;
  const ObserverFactory make = [&](std::size_t i, const sim::SimVehicle& v) {
    std::lock_guard<std::mutex> lock(mutex);
    observers[i] = std::make_unique<MetricsObserver>(v);
    return observers[i].get();
  };
  std::vector<MetricsTotals> per_flight(specs.size());
  std::vector<std::vector<FailureType>> types(specs.size());
  std::size_t done = 0;
  EvaluationResult result;
  result.pilot = name;
  result.world = world.params().name;
  result.flights = run_rollouts(
      world, specs, options.rollout, options.threads, {}, make, [&](const FlightResult& r) {
        // the flight is over: its observer can be read now
        const std::size_t i = static_cast<std::size_t>(r.spec.flight_id - first_id);
        per_flight[i] = observers[i]->finish(r.distance_m);
        per_flight[i].flights_with_intervention = r.interventions > 0;
        types[i] = observers[i]->failure_types();
        observers[i].reset();
        ++done;
        if (progress && team.leader())
          progress("evaluate " + name + ": flight " + std::to_string(done) + "/" +
                   std::to_string(specs.size()) + (team.size() > 1 ? " (rank 0's share)" : "") +
                   ", " + std::to_string(per_flight[i].failure_count()) + " failures in " +
                   std::to_string(static_cast<int>(r.distance_m)) + " m");
      });
  if (team.size() > 1) {
    // every rank's flights, in flight order, on rank 0
    const std::vector<std::string> parts =
        team.gather(share_message(result.flights, per_flight, types));
    if (!team.leader()) return result;
    result.flights.clear();
    per_flight.clear();
    types.clear();
    for (const auto& part : parts) read_share_message(part, result.flights, per_flight, types);
  }
  double sse = 0.0;
  std::int64_t labelled = 0;
  for (std::size_t i = 0; i < result.flights.size(); ++i) {
    result.totals += per_flight[i];
    result.failure_types.insert(result.failure_types.end(), types[i].begin(), types[i].end());
    sse += result.flights[i].imitation_sse;
    labelled += result.flights[i].labelled;
  }
  result.per_flight = std::move(per_flight);
  result.imitation_mse = labelled > 0 ? sse / static_cast<double>(labelled) : std::nan("");
  result.seconds = watch.elapsed();
  return result;
}

nlohmann::json EvaluationResult::to_json() const {
  const auto& t = totals;
  nlohmann::json failures = nlohmann::json::object();
  for (int i = 0; i < kFailureTypes; ++i)
    failures[to_string(static_cast<FailureType>(i))] = t.failures[i];
  nlohmann::json flights_json = nlohmann::json::array();
  for (std::size_t i = 0; i < per_flight.size(); ++i) {
    const auto& f = per_flight[i];
    flights_json.push_back({{"flight_id", flights[i].spec.flight_id},
                            {"seed", flights[i].spec.seed},
                            {"distance_m", f.distance_m},
                            {"failures", f.failure_count()},
                            {"trees_passed", f.trees_passed},
                            {"interventions", f.interventions},
                            {"goal_reached", flights[i].goal_reached}});
  }
  return {{"format", kEvaluationFormat},
          {"version", kEvaluationVersion},
          {"pilot", pilot},
          {"world", world},
          {"flights", t.flights},
          {"distance_m", t.distance_m},
          {"failures", failures},
          {"failure_count", t.failure_count()},
          {"distance_per_failure_m", number(t.distance_per_failure())},
          {"distance_per_failure_95_m", interval(t.per_failure())},
          {"distance_per_failure_excluding_fov_and_foliage_m",
           number(t.distance_per_failure_excluding_fov_and_foliage())},
          {"distance_per_failure_excluding_fov_and_foliage_95_m",
           interval(t.per_failure_excluding_fov_and_foliage())},
          {"trees_passed", t.trees_passed},
          {"metres_per_tree_passed", number(t.metres_per_tree_passed())},
          {"actively_avoided_share", number(t.active_share())},
          {"interventions", t.interventions},
          {"intervention_share", number(t.intervention_share())},
          {"imitation_mse", number(imitation_mse)},
          {"seconds", seconds},
          {"per_flight", flights_json}};
}

std::string metrics_table(const std::vector<EvaluationResult>& results) {
  auto fmt = [](double v, const char* unit = "") {
    char buf[32];
    if (std::isnan(v)) return std::string("-");
    if (std::isinf(v)) return std::string("no failure");
    std::snprintf(buf, sizeof(buf), "%.1f%s", v, unit);
    return std::string(buf);
  };
  auto imitation = [](double v) {
    char buf[32];
    if (std::isnan(v)) return std::string("-");
    std::snprintf(buf, sizeof(buf), "%.4f", v);
    return std::string(buf);
  };
  std::ostringstream os;
  char line[320];
  std::snprintf(line, sizeof(line), "%-14s %9s %8s %25s %25s %9s %8s %10s\n", "pilot", "distance",
                "failures", "m/failure [95%]", "excl fov,branch [95%]", "m/tree", "active",
                "imitation");
  os << line;
  for (const auto& r : results) {
    const auto& t = r.totals;
    const double active = t.active_share();
    std::snprintf(line, sizeof(line), "%-14s %8.0fm %8d %25s %25s %9s %8s %10s\n", r.pilot.c_str(),
                  t.distance_m, t.failure_count(), t.per_failure().str().c_str(),
                  t.per_failure_excluding_fov_and_foliage().str().c_str(),
                  fmt(t.metres_per_tree_passed()).c_str(),
                  std::isnan(active) ? "-" : fmt(100 * active, "%").c_str(),
                  imitation(r.imitation_mse).c_str());
    os << line;
  }
  return os.str();
}

}  // namespace forestpilot
