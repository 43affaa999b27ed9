// forestpilot sim render --world dense --seed 3 --seconds 10 [--command sine|zero|file] --out DIR
// forestpilot sim info --world W [--seed S] [--half-size M]
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "apps/run_options.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/sim/map.hpp"
#include "forestpilot/sim/sim_vehicle.hpp"
#include "forestpilot/sim/world.hpp"

namespace forestpilot::app {

namespace {

struct RenderArgs {
  std::string world = "dense";
  std::uint64_t seed = 0;
  double seconds = 10.0;
  std::string command = "sine";
  std::string command_file;
  std::string out = "sim-out";
  int scenario = -1;
  int every = 1;
  bool buffers = false;
  ViewArgs view;
};

std::vector<double> read_commands(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the command file (one command in [-1, 1] per line)");
  std::vector<double> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    try {
      out.push_back(std::stod(line));
    } catch (const std::exception&) {
      throw Error(path + ":" + std::to_string(n) + ": not a number: '" + line + "'");
    }
  }
  return out;
}

// False colours for a depth buffer (near = bright) and an id buffer (one colour per id).
cv::Mat depth_image(const cv::Mat& depth) {
  cv::Mat out(depth.size(), CV_8UC3);
  for (int r = 0; r < depth.rows; ++r)
    for (int c = 0; c < depth.cols; ++c) {
      const float d = depth.at<float>(r, c);
      const int v = std::isfinite(d) ? static_cast<int>(255.0 * std::exp(-d / 8.0)) : 0;
      out.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uchar>(v), static_cast<uchar>(v), static_cast<uchar>(v));
    }
  return out;
}

cv::Mat id_image(const cv::Mat& ids) {
  cv::Mat out(ids.size(), CV_8UC3);
  for (int r = 0; r < ids.rows; ++r)
    for (int c = 0; c < ids.cols; ++c) {
      const auto id = static_cast<std::uint32_t>(ids.at<std::int32_t>(r, c));
      const std::uint32_t h = id * 2654435761u;
      out.at<cv::Vec3b>(r, c) = id == 0 ? cv::Vec3b(0, 0, 0)
                                        : cv::Vec3b(static_cast<uchar>(64 + (h & 191)),
                                                    static_cast<uchar>(64 + ((h >> 8) & 191)),
                                                    static_cast<uchar>(64 + ((h >> 16) & 191)));
    }
  return out;
}

void run_render(const RenderArgs& a) {
  if (a.seconds <= 0.0) throw Error("--seconds must be > 0");
  if (a.every < 1) throw Error("--every must be >= 1");
  const sim::World world = sim::load_world(a.world, a.seed, a.view.view());
  std::vector<double> commands;
  if (a.command == "file") {
    if (a.command_file.empty()) throw Error("--command file needs --command-file PATH");
    commands = read_commands(a.command_file);
  } else if (a.command != "sine" && a.command != "zero") {
    throw Error("--command: unknown '" + a.command + "'; use sine, zero or file");
  }
  int scenario = a.scenario;
  if (scenario < 0 && world.params().arena && world.scenario_count() > 0) scenario = 0;
  sim::SimOptions opt;
  opt.seed = a.seed;
  opt.scenario = scenario;
  opt.render_depth = a.buffers;
  opt.render_ids = a.buffers;
  sim::SimVehicle drone(world, opt);
  std::filesystem::create_directories(a.out);
  std::vector<sim::MapPoint> path;
  std::vector<sim::CollisionEvent> collisions;
  Observation obs;
  int step = 0, saved = 0;
  Stopwatch sw;
  double render_time = 0.0;
  while (true) {
    Stopwatch st;
    if (!drone.next_observation(obs)) break;
    render_time += st.lap();
    const auto& s = drone.state();
    path.push_back({s.x_m, s.y_m, !drone.collisions_last_step().empty()});
    for (const auto& e : drone.collisions_last_step()) collisions.push_back(e);
    if (obs.time_s > a.seconds + 1e-9) break;
    if (step % a.every == 0) {
      char name[64];
      std::snprintf(name, sizeof(name), "frame_%05d.png", step);
      cv::imwrite((std::filesystem::path(a.out) / name).string(), obs.frame);
      if (a.buffers) {
        std::snprintf(name, sizeof(name), "depth_%05d.png", step);
        cv::imwrite((std::filesystem::path(a.out) / name).string(), depth_image(drone.depth()));
        std::snprintf(name, sizeof(name), "ids_%05d.png", step);
        cv::imwrite((std::filesystem::path(a.out) / name).string(), id_image(drone.ids()));
      }
      ++saved;
    }
    double u = 0.0;
    if (a.command == "sine") u = 0.8 * std::sin(2.0 * 3.14159265358979 * obs.time_s / 4.0);
    if (a.command == "file")
      u = step < static_cast<int>(commands.size()) ? commands[static_cast<std::size_t>(step)] : 0.0;
    drone.send_command(u);
    ++step;
  }
  // map around the flight
  sim::MapOptions mo;
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  for (const auto& p : path) {
    xmin = std::min(xmin, p.x_m);
    xmax = std::max(xmax, p.x_m);
    ymin = std::min(ymin, p.y_m);
    ymax = std::max(ymax, p.y_m);
  }
  mo.area = {xmin - 5.0, xmax + 10.0, ymin - 8.0, ymax + 8.0};
  mo.px_per_m = std::min(40.0, 2000.0 / (mo.area.xmax - mo.area.xmin));
  mo.scenario = scenario;
  const cv::Mat map = sim::draw_map(world, path, collisions, mo);
  cv::imwrite((std::filesystem::path(a.out) / "map.png").string(), map);
  std::cout << "world " << world.params().name << " seed " << a.seed << ": " << step
            << " control steps, " << saved << " frames of " << world.params().camera.width << "x"
            << world.params().camera.height << " in " << a.out << "/\n"
            << "flown " << drone.distance_flown_m() << " m, " << collisions.size() << " collisions";
  for (const auto& e : collisions)
    std::cout << "\n  t=" << e.time_s << " s  " << sim::to_string(e.kind)
              << (e.thin_tree ? " (thin)" : "") << " id " << e.obstacle_id << " at (" << e.x_m
              << ", " << e.y_m << ")";
  std::cout << "\nsimulation " << render_time << " s (" << render_time / std::max(1, step) * 1e3
            << " ms per control step), total " << sw.elapsed() << " s; map: " << a.out
            << "/map.png\n";
}

void run_info(const std::string& name, std::uint64_t seed, double half) {
  if (!(half > 0.0)) throw Error("--half-size must be > 0");
  const sim::World world = sim::World::load(name, seed);
  const auto& p = world.params();
  std::cout << "world " << p.name << " (seed " << seed << ")\n"
            << "  speed " << p.vehicle.forward_speed_mps << " m/s, altitude "
            << p.vehicle.altitude_m << " m, camera " << p.camera.width << "x" << p.camera.height
            << " " << p.camera.hfov_deg << " deg at " << p.camera.rate_hz << " Hz, control "
            << p.control_rate_hz << " Hz, latency " << p.vehicle.latency_s << " s\n";
  if (world.scenario_count() > 0) {
    std::cout << "  " << world.scenario_count() << " scenarios:";
    for (int i = 0; i < world.scenario_count(); ++i)
      std::cout << " " << world.scenario(i).name << "(" << world.scenario(i).obstacles.size()
                << ")";
    std::cout << "\n";
  }
  if (!world.explicit_obstacles().empty())
    std::cout << "  " << world.explicit_obstacles().size() << " explicit obstacles\n";
  if (p.populations.empty()) return;
  const sim::WorldStats st = world.measure(half);
  std::printf("  measured over %.0f m^2 (%d tiles of %.0f m):\n", st.area_m2, st.tiles,
              p.tile_size_m);
  std::printf("    trees       %.5f /m^2  (1 per %.1f m^2)\n", st.per_m2[0],
              st.per_m2[0] > 0 ? 1.0 / st.per_m2[0] : 0.0);
  std::printf("      large     %.5f /m^2\n      thin      %.5f /m^2\n", st.large_trees_per_m2,
              st.thin_trees_per_m2);
  for (int k = 1; k < sim::kObstacleKindCount; ++k)
    std::printf("    %-10s  %.5f /m^2\n",
                std::string(sim::to_string(static_cast<sim::ObstacleKind>(k))).c_str(),
                st.per_m2[k]);
  std::printf("  mean trunk radius %.3f m (thin trees %.3f m)\n", st.mean_trunk_radius_m,
              st.mean_thin_radius_m);
}

}  // namespace

void add_sim_command(CLI::App& app) {
  auto* sim =
      app.add_subcommand("sim", "The embedded forest simulator: render flights, world statistics");
  sim->require_subcommand(1);

  auto args = std::make_shared<RenderArgs>();
  auto* render =
      sim->add_subcommand("render", "Fly a world and write PNG frames and a top-down map");
  render
      ->add_option("--world", args->world, "Preset (arena, park, park-test, dense) or world .yaml")
      ->capture_default_str();
  render->add_option("--seed", args->seed, "World and flight seed")->capture_default_str();
  render->add_option("--seconds", args->seconds, "Flight time (s)")->capture_default_str();
  render->add_option("--command", args->command, "Lateral commands: sine, zero or file")
      ->capture_default_str();
  render->add_option("--command-file", args->command_file,
                     "One command per control step, per line");
  render->add_option("--out", args->out, "Output directory")->capture_default_str();
  render->add_option("--scenario", args->scenario, "Arena scenario index (default 0 in the arena)");
  render->add_option("--every", args->every, "Save every N-th control step's frame")
      ->capture_default_str();
  render->add_flag("--buffers", args->buffers, "Also write depth and obstacle-id images");
  args->view.add_to(*render);
  render->callback([args] { run_render(*args); });

  auto name = std::make_shared<std::string>("dense");
  auto seed = std::make_shared<std::uint64_t>(0);
  auto half = std::make_shared<double>(300.0);
  auto* info =
      sim->add_subcommand("info", "Statistics of a world measured from its generated tiles");
  info->add_option("--world", *name, "Preset or world .yaml")->capture_default_str();
  info->add_option("--seed", *seed, "World seed")->capture_default_str();
  info->add_option("--half-size", *half, "Measure over [-h, h]^2 metres")->capture_default_str();
  info->callback([name, seed, half] { run_info(*name, *seed, *half); });
}

}  // namespace forestpilot::app
