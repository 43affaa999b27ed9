#include "forestpilot/studio/teaching.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <thread>

#include "forestpilot/core/error.hpp"
#include "forestpilot/data/recording.hpp"

namespace forestpilot::studio {

namespace {

// A person's flight: they fly a demonstration (PersonPilot: the keys fly without a takeover
// while it lives, so it is made only when a demonstration is flown) and watch every flight.
class PersonFlightTeacher : public FlightTeacher {
 public:
  explicit PersonFlightTeacher(drivers::PersonAtKeys& person) : person_(person) {}
  Pilot* labeller() override { return nullptr; }  // the relabelling comes afterwards
  Pilot* demonstrator() override {
    if (!pilot_) pilot_.emplace(person_);
    return &*pilot_;
  }
  SafetyMonitor* monitor(const Pilot&) override { return &person_; }

 private:
  drivers::PersonAtKeys& person_;
  std::optional<drivers::PersonPilot> pilot_;
};

class PersonTeacher : public Teacher {
 public:
  PersonTeacher(drivers::PersonAtKeys& person, std::string labeller)
      : person_(person), labeller_(std::move(labeller)) {}
  std::string name() const override { return "human"; }
  std::string label_source() const override { return "human"; }
  std::string labeller() const override { return labeller_; }
  bool labels_online() const override { return false; }
  bool takes_over() const override { return true; }
  nlohmann::json fingerprint() const override { return {{"name", name()}}; }
  std::unique_ptr<FlightTeacher> teach(const TeacherContext&) const override {
    return std::make_unique<PersonFlightTeacher>(person_);
  }

 private:
  drivers::PersonAtKeys& person_;
  std::string labeller_;
};

std::string flight_title(const RolloutSpec& spec, std::size_t k, std::size_t n) {
  return "iteration " + std::to_string(spec.iteration) + ", flight " + std::to_string(k + 1) +
         " of " + std::to_string(n);
}

}  // namespace

std::shared_ptr<const Teacher> person_teacher(drivers::PersonAtKeys& person,
                                              const std::string& labeller) {
  return std::make_shared<PersonTeacher>(person, labeller);
}

FlightRunner person_runner(drivers::PersonAtKeys& person, LiveView& live,
                           const std::string& labeller, FlightRunner inner) {
  return [&person, &live, labeller, inner](
             const sim::World& world, const std::vector<RolloutSpec>& specs,
             const RolloutOptions& given, int, SharedRecorder recorder,
             const std::function<void(const FlightResult&)>& on_done) {
    std::vector<FlightResult> results;
    for (std::size_t k = 0; k < specs.size(); ++k) {
      RolloutSpec spec = specs[k];
      RolloutOptions options = given;
      options.teacher = person_teacher(person, labeller);  // not the simulated expert
      options.label = true;                                // a demonstration labels itself
      options.safety_takeover = true;                      // the person watches and takes over
      options.watcher = &live;
      options.pace = 1.0;
      if (!spec.pilot) spec.pilot_name = "human";  // a demonstration: the person flies
      if (!live.wait_for_page())
        throw Error(flight_title(spec, k, specs.size()) +
                    ": stopped before the page was opened; --resume flies this stage again");
      person.begin_flight();
      live.begin_flight(flight_title(spec, k, specs.size()), spec.pilot_name);
      std::vector<FlightResult> flown;
      try {
        flown = inner ? inner(world, {spec}, options, 1, recorder, {})
                      : std::vector<FlightResult>{
                            run_rollout(world, std::make_shared<const sim::Renderer>(world), spec,
                                        options, recorder)};
      } catch (...) {
        live.end_flight();
        throw;
      }
      live.end_flight();
      for (auto& r : flown) {
        if (on_done) on_done(r);
        results.push_back(std::move(r));
      }
      if (live.stopped())
        throw Error(flight_title(spec, k, specs.size()) +
                    ": stopped (a signal); --resume flies this stage again");
      if (person.emergency_requested())
        throw Error(flight_title(spec, k, specs.size()) +
                    ": stopped by the emergency button; --resume flies this stage again");
    }
    return results;
  };
}

DaggerSummary teach_dagger(DaggerOptions options, StudioServer& studio, LiveView& live,
                           drivers::PersonAtKeys& person, const std::string& labeller,
                           const TeachOptions& teach, const ProgressFn& progress) {
  options.runner = person_runner(person, live, labeller, options.runner);
  options.rollout.teacher = person_teacher(person, labeller);
  options.threads = 1;
  options.label_source = "human";
  auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  for (;;) {
    DaggerSummary summary = run_dagger(options, progress);
    if (summary.pending.empty()) return summary;
    // the label stage waits for the person: relabel the iteration in the page
    const int iteration = summary.iterations.back().iteration;
    const std::string db = iteration_recording(options.out_dir, iteration);
    studio.clear_recordings();
    const int id = studio.add_recording(db);
    const std::int64_t frames = studio.frames(id);
    const auto needed = static_cast<std::int64_t>(
        std::ceil(options.label_fraction * static_cast<double>(frames) - 1e-9));
    say("iteration " + std::to_string(iteration) + ": relabel the policy's flight at " +
        studio.url() + "#relabel (" + std::to_string(needed) + " of " + std::to_string(frames) +
        " frames needed)");
    auto last_report = std::chrono::steady_clock::now();
    for (bool first = true;; first = false) {
      const std::int64_t labelled = studio.labelled(id);
      if (labelled >= needed) break;
      const auto now = std::chrono::steady_clock::now();
      if (first || now - last_report > std::chrono::duration<double>(teach.report_s)) {
        say("iteration " + std::to_string(iteration) + ": " + std::to_string(labelled) + " of " +
            std::to_string(frames) + " frames labelled");
        last_report = now;
      }
      if (teach.stop && teach.stop->load()) {
        studio.clear_recordings();
        return summary;
      }
      std::this_thread::sleep_for(std::chrono::duration<double>(teach.poll_s));
    }
    say("iteration " + std::to_string(iteration) + ": labelled; training");
    studio.clear_recordings();
    options.resume = true;
  }
}

}  // namespace forestpilot::studio
