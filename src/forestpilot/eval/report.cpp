#include "forestpilot/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "forestpilot/core/error.hpp"
#include "forestpilot/data/recording.hpp"
#include "forestpilot/eval/plots.hpp"
#include "forestpilot/eval/reproduce.hpp"
#include "forestpilot/pilots/pilot_factory.hpp"
#include "forestpilot/sim/map.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot {

namespace fs = std::filesystem;

std::vector<double> window_contributions(const FeatureAttribution& attribution,
                                         const FeatureLayout& layout, std::span<const float> x) {
  const int groups = static_cast<int>(layout.groups().size());
  std::vector<double> out(static_cast<std::size_t>(layout.window_count() + 1) * groups, 0.0);
  std::vector<double> per_feature(layout.dim());
  attribution.contributions(x, per_feature);
  const auto group_of = layout.group_of_features();
  const auto window_of = layout.window_of_features();
  for (int i = 0; i < layout.dim(); ++i) {
    const int w = window_of[i] < 0 ? layout.window_count() : window_of[i];
    out[static_cast<std::size_t>(w) * groups + group_of[i]] += per_feature[i];
  }
  return out;
}

cv::Mat draw_command_lines(const cv::Mat& frame, double policy, double expert) {
  cv::Mat img = frame.clone();
  const int w = img.cols;
  auto x_of = [&](double u) {
    return std::clamp(static_cast<int>(std::lround(w / 2.0 - u * w / 2.0)), 1, w - 2);
  };
  cv::line(img, {x_of(expert), 0}, {x_of(expert), img.rows - 1}, cv::Scalar(40, 40, 230), 3);
  cv::line(img, {x_of(policy), 0}, {x_of(policy), img.rows - 1}, cv::Scalar(255, 255, 255), 2);
  return img;
}

cv::Mat draw_saliency(const cv::Mat& frame, const cv::Mat& saliency) {
  double top = 0.0;
  cv::minMaxLoc(saliency, nullptr, &top);
  cv::Mat scaled, heat, img;
  saliency.convertTo(scaled, CV_8U, 255.0 / std::max(top, 1e-12));
  cv::applyColorMap(scaled, heat, cv::COLORMAP_INFERNO);
  cv::addWeighted(frame, 0.45, heat, 0.55, 0.0, img);
  return img;
}

cv::Mat draw_contributions(const cv::Mat& frame, const FeatureLayout& layout,
                           const std::vector<double>& contributions, int group, double scale_px) {
  cv::Mat img = frame.clone();
  const int groups = static_cast<int>(layout.groups().size());
  const WindowGrid g = make_window_grid(frame.cols, frame.rows, layout.grid_x(), layout.grid_y());
  for (int k = 0; k < layout.window_count(); ++k) {
    double c = 0.0;
    for (int gi = 0; gi < groups; ++gi)
      if ((group < 0 && layout.groups()[gi].per_window) || gi == group)
        c += contributions[static_cast<std::size_t>(k) * groups + gi];
    const int wx = k % layout.grid_x(), wy = k / layout.grid_x();
    const cv::Point centre(g.x0(wx) + g.width / 2, g.y0(wy) + g.height / 2);
    // positive = left: the arrow points left
    const cv::Point tip(centre.x - static_cast<int>(std::lround(c * scale_px)), centre.y);
    cv::circle(img, centre, 2, cv::Scalar(255, 255, 255), cv::FILLED);
    if (tip != centre)
      cv::arrowedLine(img, centre, tip, c > 0 ? cv::Scalar(60, 230, 60) : cv::Scalar(230, 80, 230),
                      2, cv::LINE_AA, 0, 0.3);
  }
  return img;
}

namespace {

std::string num(double v, int precision = 1) {
  if (std::isnan(v)) return "-";
  if (std::isinf(v)) return "no failure";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", precision, v);
  return buf;
}
std::string pct(double v) {
  return std::isnan(v) ? "-" : num(100.0 * v, 0) + "%";
}

double share(const MetricsTotals& t, FailureType type) {
  const int n = t.failure_count();
  return n > 0 ? static_cast<double>(t.failures[static_cast<int>(type)]) / n : std::nan("");
}

const EvaluationResult* find(const std::vector<EvaluationResult>& rs, const std::string& pilot) {
  for (const auto& r : rs)
    if (r.pilot == pilot) return &r;
  return nullptr;
}

void save(const fs::path& path, const cv::Mat& img) {
  if (!cv::imwrite(path.string(), img)) throw Error(path.string() + ": cannot write the figure");
}

// Frames of a short flight of the policy with the expert's labels, and their feature vectors.
struct Grab {
  cv::Mat frame;
  std::vector<float> features;
  double policy = 0.0, expert = 0.0, time_s = 0.0;
};

class FrameGrabber : public FlightObserver {
 public:
  void on_step(const FlightStep& s) override {
    if (!s.label || s.step % 3 != 0) return;
    const double strength = std::abs(*s.label) + 0.5 * std::abs(s.pilot_command);
    if (strength < 0.2) return;
    Grab g{s.observation.frame.clone(), std::vector<float>(s.features.begin(), s.features.end()),
           s.pilot_command, *s.label, s.observation.time_s};
    grabs.push_back(std::move(g));
    if (grabs.size() > 120) grabs.erase(grabs.begin());
  }
  // Up to n frames with strong commands at least 2 s apart, in time order.
  std::vector<Grab> pick(std::size_t n) const {
    std::vector<const Grab*> order;
    for (const auto& g : grabs) order.push_back(&g);
    std::sort(order.begin(), order.end(), [](const Grab* a, const Grab* b) {
      return std::abs(a->expert) + std::abs(a->policy) > std::abs(b->expert) + std::abs(b->policy);
    });
    std::vector<Grab> out;
    for (const Grab* g : order) {
      bool far = true;
      for (const auto& o : out) far = far && std::abs(o.time_s - g->time_s) > 2.0;
      if (far) out.push_back(*g);
      if (out.size() == n) break;
    }
    std::sort(out.begin(), out.end(),
              [](const Grab& a, const Grab& b) { return a.time_s < b.time_s; });
    return out;
  }
  std::vector<Grab> grabs;
};

// Map of the last test flight of every DAgger iteration (and the expert's) over one stretch.
cv::Mat trajectory_map(const ExperimentResult& ex, const sim::World& world) {
  std::vector<const FlightResult*> flights;
  std::vector<std::string> names;
  for (const auto& r : ex.per_iteration)
    if (!r.flights.empty()) {
      flights.push_back(&r.flights.back());
      names.push_back(r.pilot);
    }
  if (const auto* expert = find(ex.test, "expert"); expert && !expert->flights.empty()) {
    flights.push_back(&expert->flights.back());
    names.push_back("expert");
  }
  if (flights.empty()) return {};
  const RolloutSpec& spec = flights.front()->spec;
  sim::MapOptions mo;
  if (spec.scenario >= 0) {
    const auto& sc = world.scenario(spec.scenario);
    mo.area = {std::min(sc.start_x_m, sc.goal_x_m) - 1.5, std::max(sc.start_x_m, sc.goal_x_m) + 1.5,
               std::min(sc.start_y_m, sc.goal_y_m) - 2.5,
               std::max(sc.start_y_m, sc.goal_y_m) + 2.5};
    mo.px_per_m = 60.0;
    mo.scenario = spec.scenario;
  } else {
    const double length = std::min(60.0, spec.distance_m);
    mo.area = {spec.start_x_m - 2.0, spec.start_x_m + length, spec.start_y_m - 8.0,
               spec.start_y_m + 8.0};
    mo.px_per_m = 14.0;
  }
  cv::Mat map = sim::draw_map(world, {}, {}, mo);
  const cv::Scalar colors[] = {{60, 60, 230}, {0, 160, 255}, {200, 120, 0}, {40, 160, 40}};
  auto to_px = [&](double x, double y) {
    return cv::Point(static_cast<int>((x - mo.area.xmin) * mo.px_per_m),
                     static_cast<int>((mo.area.ymax - y) * mo.px_per_m));
  };
  for (std::size_t f = 0; f < flights.size(); ++f) {
    const cv::Scalar color = colors[std::min<std::size_t>(f, 3)];
    const auto& tr = flights[f]->trajectory;
    for (std::size_t i = 1; i < tr.size(); ++i) {
      if (tr[i].x_m > mo.area.xmax) break;
      const double jump = std::hypot(tr[i].x_m - tr[i - 1].x_m, tr[i].y_m - tr[i - 1].y_m);
      if (jump > 1.0) continue;  // a respawn
      cv::line(map, to_px(tr[i - 1].x_m, tr[i - 1].y_m), to_px(tr[i].x_m, tr[i].y_m), color, 2,
               cv::LINE_AA);
    }
    for (const auto& c : flights[f]->collisions)
      if (c.x_m <= mo.area.xmax)
        cv::drawMarker(map, to_px(c.x_m, c.y_m), color, cv::MARKER_TILTED_CROSS, 14, 2);
    cv::putText(map, names[f], {8 + 110 * static_cast<int>(f), 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
                color, 2, cv::LINE_AA);
  }
  return map;
}

// Mean |contribution| of each visual group per bin of the predicted command, over a recording.
cv::Mat contribution_by_strength(const Policy& policy, const FeatureAttribution& attribution,
                                 const std::string& db, std::string* note) {
  const FeatureLayout& layout = policy.info().layout;
  const int groups = static_cast<int>(layout.groups().size());
  const std::vector<std::string> bins = {"<-0.5",   "-0.5..-0.25", "-0.25..0",
                                         "0..0.25", "0.25..0.5",   ">0.5"};
  std::vector<std::vector<double>> sums(groups, std::vector<double>(bins.size(), 0.0));
  std::vector<int> counts(bins.size(), 0);
  std::int64_t n = 0;
  for (const auto& file : recording_files(db))  // one file, or the shards of an MPI job
    RecordingReader(file).for_each_sample({}, [&](const Sample& s) {
      const double u = policy.predict({.features = s.features});
      const int b = u < -0.5 ? 0 : u < -0.25 ? 1 : u < 0 ? 2 : u < 0.25 ? 3 : u < 0.5 ? 4 : 5;
      const auto c = window_contributions(attribution, layout, s.features);
      for (int gi = 0; gi < groups; ++gi) {
        double total = 0.0;
        for (int k = 0; k <= layout.window_count(); ++k)
          total += c[static_cast<std::size_t>(k) * groups + gi];
        sums[gi][b] += std::abs(total);
      }
      ++counts[b];
      ++n;
    });
  std::vector<plots::Series> series;
  const cv::Scalar colors[] = {{180, 110, 40}, {40, 140, 250},  {40, 200, 230}, {70, 170, 70},
                               {150, 80, 150}, {120, 120, 120}, {60, 60, 200}};
  for (int gi = 0; gi < groups; ++gi) {
    plots::Series s{layout.groups()[gi].name, {}, colors[gi % 7]};
    for (std::size_t b = 0; b < bins.size(); ++b)
      s.values.push_back(counts[b] ? sums[gi][b] / counts[b] : 0.0);
    series.push_back(s);
  }
  if (note) *note = std::to_string(n) + " frames of " + fs::path(db).filename().string();
  return plots::stacked_shares("Share of |contribution| by predicted command", bins, series);
}

// ---- the report, section by section (write_report runs them in this order) ----

// The title, how the run was made, and the note on a reduced scale.
void write_title(std::ostream& md, const ReproduceResult& result) {
  const bool quick = result.options.quick;
  md << "# forestpilot: the paper's experiments in the embedded simulator\n\n";
  md << "Reproduction of Ross et al., *Learning Monocular Reactive UAV Control in Cluttered "
        "Natural Environments* (ICRA 2013) with `forestpilot reproduce"
     << (quick ? " --quick" : "") << "` (seed " << result.options.seed << ", "
     << result.options.threads << " threads, " << num(result.seconds / 60.0) << " min). "
     << "Every number below was computed by this run; the *paper* column is the paper's own.\n\n";
  if (result.options.scale)
    md << "> **Custom scale**: park " << num(result.scale.park_training_m, 0) << " m training / "
       << num(result.scale.park_test_m, 0) << " m test, dense "
       << num(result.scale.dense_training_m, 0) << " m / " << num(result.scale.dense_test_m, 0)
       << " m, " << result.scale.arena_test_rounds << " test passes over the arena, "
       << result.scale.grid_x << "x" << result.scale.grid_y
       << " windows; run `forestpilot reproduce` for the paper's distances.\n\n";
  else if (quick)
    md << "> **Quick scale**: training and test distances are cut down (park "
       << num(result.scale.park_training_m, 0) << " m training / "
       << num(result.scale.park_test_m, 0) << " m test, dense "
       << num(result.scale.dense_training_m, 0) << " m / " << num(result.scale.dense_test_m, 0)
       << " m) so that the job runs in minutes; run `forestpilot reproduce` for the paper's "
          "distances. Few failures over short distances make the per-failure numbers noisy.\n\n";
}

// The table of DAgger's iterations, the policy selection, and in the arena the interventions
// after each iteration.
void write_dagger_iterations(std::ostream& md, const ExperimentResult& ex, bool arena) {
  md << "### DAgger iterations\n\n";
  md << "| iteration | pilot in control | flights | distance (m) | collisions | interventions "
        "| flights with intervention | frames | imitation loss of pilot | lambda |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|\n";
  auto iteration_row = [&](const std::string& label, const IterationSummary& it,
                           const std::string& lambda) {
    md << "| " << label << " | " << it.pilot << " | " << it.flights << " | " << num(it.distance_m)
       << " | " << it.collisions << " | " << it.interventions << " | "
       << it.flights_with_intervention << "/" << it.flights << " | " << it.frames << " | "
       << num(it.imitation_mse, 4) << " | " << lambda << " |\n";
  };
  for (const auto& it : ex.dagger.iterations)
    iteration_row(std::to_string(it.iteration), it,
                  it.training.details.contains("lambda")
                      ? num(it.training.details["lambda"].get<double>(), 1)
                      : std::string("-"));
  // the last policy's own flights: not trained on, so no lambda
  if (ex.dagger.validation.flights > 0) iteration_row("validation", ex.dagger.validation, "-");
  md << "\nPolicy selection (imitation loss of each policy on flights it flew itself): ";
  for (std::size_t i = 0; i < ex.dagger.policy_scores.size(); ++i)
    md << (i ? ", " : "") << "policy-" << i + 1 << " " << num(ex.dagger.policy_scores[i], 4);
  md << "; returned: policy-" << ex.dagger.best_policy << ". Behaviour cloning used "
     << ex.cloning.labelled_frames << " expert frames (DAgger: " << ex.dagger.labelled_frames
     << ").\n\n";
  if (!arena) return;
  // policy-n flew iteration n + 1; the last policy flew the validation pass
  md << "Paper: interventions fall each iteration; none after the 3rd. Here, scenarios in "
        "which the expert took over while the policy trained after iteration n flew: ";
  for (std::size_t i = 1; i < ex.dagger.iterations.size(); ++i) {
    const auto& it = ex.dagger.iterations[i];
    md << (i > 1 ? ", " : "") << "after iteration " << it.iteration - 1 << " (" << it.pilot << ") "
       << it.flights_with_intervention << "/" << it.flights;
  }
  const auto& v = ex.dagger.validation;
  if (v.flights > 0)
    md << ", after iteration " << v.iteration << " (" << v.pilot << ", validation flights) "
       << v.flights_with_intervention << "/" << v.flights;
  md << ".\n\n";
}

// The sentence after a test table: DAgger against each other pilot, ranked only where the 95%
// intervals of the distance per failure say so.
void write_ranking(std::ostream& md, const std::vector<EvaluationResult>& rs) {
  md << "\nm per failure: the value and its 95% interval (failures as a Poisson process over "
        "the distance flown).";
  const auto* dagger = find(rs, "dagger");
  for (const char* other : {"cloning", "flow-balance", "straight"}) {
    const auto* o = find(rs, other);
    if (!dagger || !o) continue;
    const auto a = dagger->totals.per_failure(), b = o->totals.per_failure();
    md << " DAgger against " << other << ": "
       << (a.overlaps(b) ? "the intervals overlap, this test does not rank them"
                         : std::string(a.value_m > b.value_m ? "DAgger flies farther"
                                                             : "DAgger flies less far") +
                               ", the intervals do not overlap")
       << ".";
  }
  md << "\n\n";
}

// One table of test flights `rs` (in `where`): every metric for each pilot, with the paper's.
void write_test_table(std::ostream& md, const ExperimentResult& ex,
                      const std::vector<EvaluationResult>& rs, const std::string& where,
                      bool arena) {
  md << "### Test flights: " << where << "\n\n";
  md << "| metric | paper (DAgger) | DAgger | cloning | expert | flow balance | straight |\n";
  md << "|---|---|---|---|---|---|---|\n";
  auto row = [&](const std::string& name, const std::string& paper, auto value) {
    md << "| " << name << " | " << paper;
    for (const char* p : {"dagger", "cloning", "expert", "flow-balance", "straight"}) {
      const auto* r = find(rs, p);
      md << " | " << (r ? value(*r) : std::string("-"));
    }
    md << " |\n";
  };
  const bool park = ex.name == "park", dense = ex.name == "dense";
  row("distance flown (m)", "", [](const EvaluationResult& r) { return num(r.totals.distance_m); });
  row("failures", "",
      [](const EvaluationResult& r) { return std::to_string(r.totals.failure_count()); });
  row("m per failure (all)",
      park    ? "~50"
      : dense ? "~40"
              : "",
      [](const EvaluationResult& r) { return r.totals.per_failure().str(); });
  row("m per failure (excl. FOV, branches)", park || dense ? "~120" : "",
      [](const EvaluationResult& r) {
        return r.totals.per_failure_excluding_fov_and_foliage().str();
      });
  row("m per tree passed",
      park    ? "7.5"
      : dense ? "5"
              : "",
      [](const EvaluationResult& r) { return num(r.totals.metres_per_tree_passed()); });
  row("trees actively avoided",
      park    ? "41% (pilot 54%)"
      : dense ? "62% (pilot 66%)"
              : "",
      [](const EvaluationResult& r) { return pct(r.totals.active_share()); });
  row("failures: too narrow FOV", park ? "29.3%" : "",
      [](const EvaluationResult& r) { return pct(share(r.totals, FailureType::too_narrow_fov)); });
  row("failures: leaves and branches", park ? "31.7%" : "", [](const EvaluationResult& r) {
    return pct(share(r.totals, FailureType::leaves_and_branches));
  });
  row("imitation loss vs expert", "",
      [](const EvaluationResult& r) { return num(r.imitation_mse, 4); });
  if (arena)
    row("scenarios reaching the goal", "all after iteration 3", [](const EvaluationResult& r) {
      int n = 0;
      for (const auto& f : r.flights) n += f.goal_reached && f.collisions.empty();
      return std::to_string(n) + "/" + std::to_string(r.flights.size());
    });
  write_ranking(md, rs);
}

// The figures of the metrics: the test trajectories, the distance per failure by iteration, and
// the failure types.
void write_metric_figures(std::ostream& md, const fs::path& out, const ExperimentResult& ex,
                          const sim::World& world) {
  const std::string tag = ex.name;
  if (cv::Mat map = trajectory_map(ex, world); !map.empty()) {
    save(out / "figures" / ("trajectories_" + tag + ".png"), map);
    md << "![Test trajectories per DAgger iteration and the expert's, " << ex.name
       << "](figures/trajectories_" << tag
       << ".png)\n\n*Top-down map of one test line: "
          "trajectories of the policy after each iteration and of the expert; crosses are "
          "collisions.*\n\n";
  }
  // distance per failure by iteration
  {
    std::vector<std::string> cats;
    plots::Series all{"all failures", {}, {60, 60, 220}},
        excl{"excl. FOV and branches", {}, {200, 120, 0}};
    for (const auto& r : ex.per_iteration) {
      cats.push_back(r.pilot);
      all.values.push_back(r.totals.distance_per_failure());
      excl.values.push_back(r.totals.distance_per_failure_excluding_fov_and_foliage());
    }
    for (const char* p : {"cloning", "expert"})
      if (const auto* r = find(ex.test, p)) {
        cats.push_back(p);
        all.values.push_back(r->totals.distance_per_failure());
        excl.values.push_back(r->totals.distance_per_failure_excluding_fov_and_foliage());
      }
    save(out / "figures" / ("distance_per_failure_" + tag + ".png"),
         plots::bar_chart("Distance per failure, " + ex.name + " test lines", "m", cats,
                          {all, excl}));
    md << "![Distance per failure by iteration](figures/distance_per_failure_" << tag
       << ".png)\n\n";
  }
  // failure types
  {
    std::vector<std::string> cats;
    std::vector<plots::Series> parts;
    for (int t = 0; t < kFailureTypes; ++t)
      parts.push_back({to_string(static_cast<FailureType>(t)), {}, plots::failure_color(t)});
    auto add = [&](const EvaluationResult& r) {
      cats.push_back(r.pilot);
      for (int t = 0; t < kFailureTypes; ++t) parts[t].values.push_back(r.totals.failures[t]);
    };
    if (const auto* r = find(ex.test, "expert")) add(*r);
    for (const auto& r : ex.per_iteration) add(r);
    if (const auto* r = find(ex.test, "cloning")) add(*r);
    save(out / "figures" / ("failure_types_" + tag + ".png"),
         plots::stacked_shares("Failure types, " + ex.name, cats, parts));
    md << "![Failure types](figures/failure_types_" << tag << ".png)\n\n";
  }
}

// Frames of a short test flight of DAgger's best policy, with the expert's labels.
std::vector<Grab> grab_policy_frames(const ReproduceResult& result, const sim::World& world,
                                     const std::shared_ptr<const Policy>& policy) {
  const FeatureLayout& layout = policy->info().layout;
  EvaluationOptions eo;
  eo.seeds = {result.options.seed};
  eo.distance_m = world.params().arena ? 10.0 : std::min(60.0, result.scale.park_test_m);
  auto specs = test_flights(world, eo);
  // the arena: its last scenario has two obstacles (the first is empty)
  specs.erase(specs.begin(), specs.end() - 1);
  specs[0].pilot = policy_pilot_factory(policy, false, "dagger");
  specs[0].pilot_name = "dagger";
  FrameGrabber grabber;
  RolloutOptions ro;
  ro.safety_takeover = false;
  ro.features.grid_x = layout.grid_x();
  ro.features.grid_y = layout.grid_y();
  run_rollouts(world, specs, ro, 1, {}, [&](std::size_t, const sim::SimVehicle&) {
    return static_cast<FlightObserver*>(&grabber);
  });
  return grabber.pick(4);
}

// The grabbed frames side by side, with the policy's and the expert's commands drawn.
void write_frames_figure(std::ostream& md, const fs::path& out, const std::string& tag,
                         const std::vector<Grab>& grabs) {
  std::vector<cv::Mat> frames;
  std::vector<std::string> captions;
  for (const auto& g : grabs) {
    frames.push_back(draw_command_lines(g.frame, g.policy, g.expert));
    captions.push_back("t=" + num(g.time_s) + " s  policy " + num(g.policy, 2) + "  expert " +
                       num(g.expert, 2));
  }
  save(out / "figures" / ("frames_" + tag + ".png"), plots::hstack(frames, captions, 200));
  md << "![Camera frames](figures/frames_" << tag
     << ".png)\n\n*Camera frames of a DAgger policy flight: white line = the policy's "
        "command, red line = the expert's (centre = straight, left edge = full left).*\n\n";
}

// The contributions of each feature group at every window, for the grabbed frame with the
// strongest command.
void write_contributions_figure(std::ostream& md, const fs::path& out, const std::string& tag,
                                const FeatureAttribution& attribution, const FeatureLayout& layout,
                                const std::vector<Grab>& grabs) {
  const Grab& g = *std::max_element(grabs.begin(), grabs.end(), [](const Grab& a, const Grab& b) {
    return std::abs(a.policy) < std::abs(b.policy);
  });
  const auto c = window_contributions(attribution, layout, g.features);
  double max_c = 1e-9;
  const int groups = static_cast<int>(layout.groups().size());
  for (int k = 0; k < layout.window_count(); ++k)
    for (int gi = 0; gi < groups; ++gi)
      max_c = std::max(max_c, std::abs(c[static_cast<std::size_t>(k) * groups + gi]));
  const double px = 0.45 * g.frame.cols / layout.grid_x() / max_c;
  std::vector<cv::Mat> panels;
  std::vector<std::string> names;
  for (int gi = 0; gi < groups; ++gi)
    if (layout.groups()[gi].per_window) {
      double total = 0.0;
      for (int k = 0; k <= layout.window_count(); ++k)
        total += c[static_cast<std::size_t>(k) * groups + gi];
      panels.push_back(draw_contributions(g.frame, layout, c, gi, px));
      names.push_back(layout.groups()[gi].name + " " + num(total, 2));
    }
  panels.push_back(draw_contributions(g.frame, layout, c, -1, px / 2));
  names.push_back("combined, command " + num(g.policy, 2));
  save(out / "figures" / ("contributions_" + tag + ".png"), plots::hstack(panels, names, 180));
  md << "![Feature contributions](figures/contributions_" << tag
     << ".png)\n\n*Contribution of each feature group to the predicted command at every "
        "window (arrow to the left = towards a left command), and the group's total.*\n\n";
}

// For a policy on pixels: its gradient saliency over each grabbed frame, with the command lines.
void write_saliency_figure(std::ostream& md, const fs::path& out, const std::string& tag,
                           const FrameSaliency& saliency, const std::vector<Grab>& grabs) {
  std::vector<cv::Mat> frames;
  std::vector<std::string> captions;
  for (const auto& g : grabs) {
    const cv::Mat map = saliency.saliency({.frame = g.frame, .features = g.features});
    frames.push_back(draw_command_lines(draw_saliency(g.frame, map), g.policy, g.expert));
    captions.push_back("policy " + num(g.policy, 2) + "  expert " + num(g.expert, 2));
  }
  save(out / "figures" / ("saliency_" + tag + ".png"), plots::hstack(frames, captions, 200));
  md << "![Saliency](figures/saliency_" << tag
     << ".png)\n\n*Where the network looks: the gradient of its command with respect to each "
        "pixel (bright = the command depends most on it), over the frames above, with the "
        "policy's (white) and the expert's (red) command lines.*\n\n";
}

// The last DAgger iteration's recording, or empty when it was not kept.
std::string last_recording(const ExperimentResult& ex) {
  const fs::path last_db =
      fs::path(ex.dagger.iterations.back().model_path).parent_path() /
      ("iteration-" + std::to_string(ex.dagger.iterations.back().iteration) + ".db");
  try {
    recording_files(last_db.string());
  } catch (const Error&) {
    return {};
  }
  return last_db.string();
}

// The share of each feature group in the contributions, by command strength, over recording `db`.
void write_strength_figure(std::ostream& md, const fs::path& out, const std::string& tag,
                           const Policy& policy, const FeatureAttribution& attribution,
                           const std::string& db) {
  std::string note;
  save(out / "figures" / ("contribution_by_strength_" + tag + ".png"),
       contribution_by_strength(policy, attribution, db, &note));
  md << "![Contribution by command strength](figures/contribution_by_strength_" << tag
     << ".png)\n\n*Share of each group in the absolute contribution, by predicted command (" << note
     << "). The paper: Laws and Radon matter most for small commands, structure "
        "tensor and flow for strong ones.*\n\n";
}

// The figures of DAgger's best policy in flight: frames with the commands, the contributions of
// the feature groups (for a policy that offers them), and the contribution by command strength.
void write_policy_figures(std::ostream& md, const fs::path& out, const ReproduceResult& result,
                          const ExperimentResult& ex, const sim::World& world) {
  try {
    const auto policy = load_policy(ex.dagger.best_model_path);
    const FeatureLayout& layout = policy->info().layout;
    const FeatureAttribution* attribution = policy->attribution();
    const auto grabs = grab_policy_frames(result, world, policy);
    if (!grabs.empty()) write_frames_figure(md, out, ex.name, grabs);
    if (const FrameSaliency* saliency = policy->frame_saliency(); saliency && !grabs.empty()) {
      write_saliency_figure(md, out, ex.name, *saliency, grabs);
    } else if (!attribution) {
      md << "*The policy's format (" << policy->info().format
         << ") offers no per-feature contributions: no contribution figures.*\n\n";
    } else if (!grabs.empty()) {
      write_contributions_figure(md, out, ex.name, *attribution, layout, grabs);
    }
    // contribution by command strength over the last iteration's data
    const std::string last_db = last_recording(ex);
    if (attribution && !last_db.empty())
      write_strength_figure(md, out, ex.name, *policy, *attribution, last_db);
  } catch (const Error& e) {
    md << "(figures of camera frames could not be drawn: " << e.what() << ")\n\n";
  }
}

// One experiment's section: DAgger's iterations, the test tables, the figures.
void write_experiment(std::ostream& md, const fs::path& out, const ReproduceResult& result,
                      const ExperimentResult& ex) {
  const sim::World world = sim::World::load(ex.world, result.options.seed);
  const bool arena = world.params().arena;
  md << "## " << ex.name << " (" << ex.world << ", " << num(ex.speed_mps, 2) << " m/s, "
     << world.params().camera.width << "x" << world.params().camera.height << ")\n\n";
  write_dagger_iterations(md, ex, arena);
  write_test_table(
      md, ex, ex.test,
      ex.world + (arena ? " scenarios, no takeover" : " (new lines of the training forest)"),
      arena);
  if (!ex.test_second.empty())
    write_test_table(md, ex, ex.test_second, ex.second_world + " (unseen forest)", arena);
  if (ex.name == "park")
    md << "Paper: the pilot flew over 220 m with no failure; in the test area the policy flew "
          "100 m without a crash.\n\n";
  if (ex.name == "dense") md << "Paper: the pilot flew ~80 m per failure (all types).\n\n";
  write_metric_figures(md, out, ex, world);
  write_policy_figures(md, out, result, ex, world);
}

// The feature ablation's table, when it ran.
void write_ablation(std::ostream& md, const ReproduceResult& result) {
  if (result.ablation.empty()) return;
  md << "## Feature ablation (" << result.ablation_data << ")\n\n";
  md << "| removed | held-out imitation loss | change | paper |\n|---|---|---|---|\n";
  for (const auto& r : result.ablation)
    md << "| " << r.removed << " | " << num(r.heldout_mse, 5) << " | "
       << (r.removed == "none" ? "-" : (r.change >= 0 ? "+" : "") + num(100 * r.change, 1) + "%")
       << " | "
       << (r.removed == "flow"               ? "+6.5%"
           : r.removed == "structure_tensor" ? "most important"
           : r.removed == "laws"             ? "second"
                                             : "")
       << " |\n";
  md << "\n";
}

// The time per control step of each stage of the spine, over DAgger's flights.
void write_speed(std::ostream& md, const ReproduceResult& result) {
  if (result.experiments.empty()) return;
  md << "## Speed (per control step, this machine)\n\n| experiment | features (ms) | pilots (ms) "
        "| simulator (ms) |\n|---|---|---|---|\n";
  for (const auto& ex : result.experiments) {
    StageTimes t;
    std::int64_t steps = 0;
    for (const auto& it : ex.dagger.iterations)
      for (const auto& f : it.results) {
        t.features_s += f.times.features_s;
        t.pilot_s += f.times.pilot_s;
        t.vehicle_s += f.times.vehicle_s;
        steps += f.steps;
      }
    if (steps > 0)
      md << "| " << ex.name << " | " << num(1e3 * t.features_s / steps, 2) << " | "
         << num(1e3 * t.pilot_s / steps, 2) << " | " << num(1e3 * t.vehicle_s / steps, 2) << " |\n";
  }
  md << "\nThe paper computed its features at 15 Hz with a GPU for the optical flow.\n";
}

}  // namespace

void write_report(const ReproduceResult& result, const std::string& dir,
                  const std::function<void(std::string_view)>& progress) {
  const fs::path out(dir);
  fs::create_directories(out / "figures");
  std::ostringstream md;
  write_title(md, result);
  for (const auto& ex : result.experiments) {
    write_experiment(md, out, result, ex);
    if (progress) progress("report: " + ex.name + " written");
  }
  write_ablation(md, result);
  if (result.beyond) md << beyond_section(*result.beyond, result.beyond_options);
  write_speed(md, result);
  std::ofstream f(out / "report.md");
  f << md.str();
  if (!f) throw Error((out / "report.md").string() + ": cannot write the report");
}

}  // namespace forestpilot
