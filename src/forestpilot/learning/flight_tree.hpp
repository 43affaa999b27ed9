// One fixed order in which the statistics of many flights add up, whatever the number of
// processes: the same training data give the same model bit for bit on one process or on the
// ranks of an MPI job (docs/cluster.md).
//
// Floating-point addition is not associative, so the order of the sums is part of the result.
// Each flight's samples go into statistics of their own (a leaf: a training and a held-out
// SufficientStatistics sharing one d x d matrix), and leaves are combined in one binary tree over
// the flight index: node [lo, hi) is node [lo, lo + p) merged with node [lo + p, hi), p the largest
// power of two below hi - lo (the left node absorbs the right one). The shape depends only on the
// number of flights.
//
//     FlightTree tree(dim, options, 0);                 // streaming, one process
//     for each sample: tree.flight(f).first.add(x, y)  // flights in non-decreasing order
//     std::optional<StatisticsPair> all = tree.fold(flights);
//
// reduce_flight_tree() evaluates the same tree over a Team: each rank folds the largest nodes
// inside its share of the flights (Team::share), and a node that spans two ranks is completed on
// the rank of its first flight after the other sends it its part (the triangle of each set with
// samples: at most one d x d matrix, 298 MB at d = 6099). The root ends on rank 0.
//
// Memory: a fold holds at most one node per level, log2(flights) + 1 nodes at its peak; a node
// keeps the triangle of each of its sets that has samples (half a matrix when only one has).
#pragma once

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "forestpilot/core/team.hpp"
#include "forestpilot/learning/statistics.hpp"

namespace forestpilot {

// Training and held-out statistics of one node (SufficientStatistics::make_pair).
using StatisticsPair = std::pair<SufficientStatistics, SufficientStatistics>;

// Node [lo, hi)'s split point (hi - lo >= 2).
int flight_tree_split(int lo, int hi);

// `left` absorbs `right`; an empty side (nullopt: no sample) leaves the other as it is.
void merge_nodes(std::optional<StatisticsPair>& left, std::optional<StatisticsPair>& right);

// Folds leaves first, first + 1, ... into the canonical nodes of [first, last) as they come.
class FlightTree {
 public:
  FlightTree(int dim, StatisticsOptions options, int first_flight);
  // The leaf of flight `index` (allocated on first use). Throws forestpilot::Error when `index`
  // is below a flight already given (samples of a flight must be contiguous).
  StatisticsPair& flight(int index);
  // Node [first, last) (last > every flight given); nullopt when no flight had a sample.
  std::optional<StatisticsPair> fold(int last);

 private:
  struct Entry {
    int size = 1;  // leaves under this node: a power of two while on the stack
    std::optional<StatisticsPair> stats;
  };
  void push_empty_until(int index);
  void push(std::optional<StatisticsPair> leaf);

  int dim_;
  StatisticsOptions options_;
  int first_;
  int next_;                            // leaves pushed so far: first_ .. next_ - 1
  std::optional<StatisticsPair> open_;  // leaf next_ while it takes samples
  std::vector<Entry> stack_;
};

// Node [0, flights) over `team`. `local(lo, hi)` returns node [lo, hi) of flights this rank owns
// (a FlightTree over them); it is called in increasing order of lo. Returns the root on rank 0 and
// nullopt elsewhere (and on rank 0 when no flight had a sample).
std::optional<StatisticsPair> reduce_flight_tree(
    int flights, int dim, const StatisticsOptions& options, const Team& team,
    const std::function<std::optional<StatisticsPair>(int lo, int hi)>& local);

}  // namespace forestpilot
