// forestpilot train --data a.db [b.db ...] --out model.json [--lambda auto|VALUE]
// forestpilot train --data a.db --out trees.json --learner boosted [--learner-options JSON]
// forestpilot train --data a.db --out cnn.pt --learner cnn [--learner-options JSON]
// forestpilot train --csv features.csv --out model.json [--grid 15x7]
//
// Grouped ridge regression (docs/spec/learning.md) on recorded or CSV feature vectors, streamed
// through sufficient statistics: memory depends on the feature dimension, not on the number of
// frames. Another learner (--learner, docs/learners.md) trains on the recordings through the
// Learner interface, as DAgger's train stage does.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "apps/option_error.hpp"
#include "apps/run_options.hpp"
#include "forestpilot/cluster/mpi_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/core/stopwatch.hpp"
#include "forestpilot/data/datasets.hpp"
#include "forestpilot/vision/windows.hpp"

namespace forestpilot::app {
namespace {

struct TrainArgs {
  std::vector<std::string> data;
  std::string csv;
  std::string out;
  LearnerArgs learner;
  std::string grid;  // "NXxNY"; empty = the data's own (recordings) or 15x7 (CSV)
  std::vector<int> iterations;
  std::string label_source = "expert";
  double heldout_fraction = 0.2;
  std::string precision = "float32";
  bool quiet = false;
};

std::pair<int, int> grid_of(const std::string& grid) {
  int nx = 0, ny = 0;
  parse_grid(grid, nx, ny, "--grid");
  return {nx, ny};
}

void run_train(const TrainArgs& a) {
  if (a.data.empty() == a.csv.empty())
    throw Error("train: pass either --data FILE.db [FILE.db ...] or --csv FILE.csv");
  TrainerOptions options;
  options.lambda = parse_lambda(a.learner.lambda);
  options.heldout_fraction = a.heldout_fraction;
  if (a.precision == "float64")
    options.statistics.precision = BatchPrecision::kFloat64;
  else if (a.precision != "float32")
    throw Error("--precision '" + a.precision + "': expected float32 or float64");
  static constexpr OptionOfField kOptions[] = {{"lambda", "--lambda"},
                                               {"heldout_fraction", "--heldout-fraction"}};
  if (const Validity v = options.is_valid(); !v) throw option_error(v.invalid(), kOptions, "train");

  // progress on stderr, the summary on stdout
  const auto log = std::make_shared<spdlog::logger>(
      "train", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  const auto progress = [&](std::string_view line) {
    if (!a.quiet && process_team().leader()) log->info("{}", line);
  };
  Stopwatch watch;
  // under mpirun the ranks share the recordings' flights; rank 0 solves and writes the model
  const Team& team = process_team();
  std::optional<TrainingResult> trained = [&]() -> std::optional<TrainingResult> {
    if (!a.csv.empty()) {
      if (a.learner.learner != "ridge")
        throw Error(
            "--csv: only the ridge learner trains on a CSV file; pass recordings with "
            "--data to train learner " +
            a.learner.learner);
      if (team.size() > 1)
        throw Error("--csv: a CSV file is read by one process; train on it without mpirun");
      const CsvDataset csv(a.csv);
      const auto [nx, ny] = grid_of(a.grid.empty() ? "15x7" : a.grid);
      return csv.train(csv.paper_layout(nx, ny), options, progress);
    }
    for (const auto& p : a.data) {
      try {
        recording_files(p);
      } catch (const Error& e) {
        throw Error(std::string("--data: ") + e.what());
      }
    }
    if (!a.grid.empty()) {
      const auto [nx, ny] = grid_of(a.grid);
      for (const auto& p : a.data) {
        const RecordingReader reader(recording_files(p).front());
        if (reader.layout().grid_x() != nx || reader.layout().grid_y() != ny)
          throw Error(p + ": holds features of layout '" + reader.layout().describe() +
                      "', not of a " + a.grid + " grid; drop --grid or record with that grid");
      }
    }
    SampleFilter filter;
    filter.iterations = a.iterations;
    filter.label_source = a.label_source;
    if (a.learner.learner != "ridge") {
      const auto learner = a.learner.make();
      const RecordingDataset data(a.data, filter);
      const FitSummary s = learner->fit(data, a.out, progress, team);
      if (team.leader())
        std::cout << "trained " << a.out << " (" << data.layout().describe() << ")\n"
                  << s.brief << "\n"
                  << "total " << watch.elapsed() << " s\n";
      return std::nullopt;
    }
    return train_on_recordings(a.data, filter, options, progress, team);
  }();
  if (!trained) return;  // another learner, or a rank other than 0 (its share is in the model)
  TrainingResult& result = *trained;
  result.model.save(a.out);

  const TrainingSummary& s = result.summary;
  std::cout << "trained " << a.out << " (" << result.model.layout.describe() << ")\n"
            << s.brief() << "\n"
            << "total " << watch.elapsed() << " s\n";
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* cmd = app.add_subcommand(
      "train",
      "Train a controller on recorded flights: grouped ridge regression (the paper's), or "
      "another learner (--learner)");
  cmd->add_option("--data", args->data,
                  "Recordings (SQLite) to train on, all of one layout; a recording an MPI job "
                  "wrote as shards (NAME.rank-R-of-N.db) by its NAME.db");
  cmd->add_option("--csv", args->csv,
                  "CSV of feature vectors instead: header 'radon[0],...,[flight,]label'")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", args->out,
                  "Model file to write (JSON; a TorchScript archive, .pt, for --learner cnn)")
      ->required();
  args->learner.add_to(*cmd);
  cmd->add_option("--grid", args->grid,
                  "Window grid NXxNY: the CSV's (default 15x7), or a check of the recordings'");
  cmd->add_option("--iterations", args->iterations,
                  "Train only on frames of these DAgger iterations (default: all)")
      ->delimiter(',');
  cmd->add_option("--label-source", args->label_source,
                  "Train on the labels of this source (expert, human, ...)")
      ->capture_default_str();
  cmd->add_option("--heldout-fraction", args->heldout_fraction,
                  "Share of flights held out to choose lambda (every round(1/f)-th flight)")
      ->capture_default_str();
  cmd->add_option("--precision", args->precision,
                  "Precision of each batch's rank-k product: float32 (fast) or float64")
      ->capture_default_str();
  cmd->add_flag("--quiet,-q", args->quiet, "No progress lines on stderr");
  cmd->callback([args] { run_train(*args); });
}

}  // namespace forestpilot::app
