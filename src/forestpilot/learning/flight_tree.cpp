#include "forestpilot/learning/flight_tree.hpp"

#include <algorithm>
#include <cassert>
#include <span>
#include <string>

#include "forestpilot/core/error.hpp"

namespace forestpilot {

int flight_tree_split(int lo, int hi) {
  assert(hi - lo >= 2);
  int p = 1;
  while (2 * p < hi - lo) p *= 2;
  return lo + p;
}

void merge_nodes(std::optional<StatisticsPair>& left, std::optional<StatisticsPair>& right) {
  if (!right) return;
  if (!left) {
    left = std::move(right);
  } else {
    left->first.merge(right->first);
    left->second.merge(right->second);
  }
  right.reset();
}

FlightTree::FlightTree(int dim, StatisticsOptions options, int first_flight)
    : dim_(dim), options_(options), first_(first_flight), next_(first_flight) {}

void FlightTree::push(std::optional<StatisticsPair> leaf) {
  if (leaf) {
    // the leaf is complete: only its totals stay (the batch buffers are freed)
    leaf->first.release_buffers();
    leaf->second.release_buffers();
  }
  stack_.push_back({1, std::move(leaf)});
  ++next_;
  // equal neighbours form their parent (a binary counter over the leaves)
  while (stack_.size() >= 2 && stack_[stack_.size() - 2].size == stack_.back().size) {
    Entry right = std::move(stack_.back());
    stack_.pop_back();
    merge_nodes(stack_.back().stats, right.stats);
    stack_.back().size *= 2;
  }
}

void FlightTree::push_empty_until(int index) {
  if (open_) push(std::exchange(open_, std::nullopt));
  while (next_ < index) push(std::nullopt);
}

StatisticsPair& FlightTree::flight(int index) {
  if (open_ && index == next_) return *open_;
  if (index < next_)
    throw Error("training: a sample of flight " + std::to_string(index + 1) +
                " comes after samples of flight " + std::to_string(next_ + (open_ ? 1 : 0)) +
                "; give each flight's samples together, flights in order");
  push_empty_until(index);
  open_.emplace(SufficientStatistics::make_pair(dim_, options_));
  return *open_;
}

std::optional<StatisticsPair> FlightTree::fold(int last) {
  assert(last >= next_);
  push_empty_until(last);
  // the remaining nodes, right to left: each absorbs everything right of it
  std::optional<StatisticsPair> acc;
  while (!stack_.empty()) {
    std::optional<StatisticsPair> left = std::move(stack_.back().stats);
    stack_.pop_back();
    merge_nodes(left, acc);
    acc = std::move(left);
  }
  first_ = next_ = last;
  return acc;
}

namespace {

// numbers per message of a node's matrix (8 MB)
constexpr std::size_t kChunk = std::size_t{1} << 20;

// The columns of the strict triangle `side` owns in its pair's matrix, in consecutive groups of at
// most kChunk numbers (or one column), each given to `chunk` as the column segments it spans.
void for_each_chunk(SufficientStatistics& side,
                    const std::function<void(const std::vector<std::span<double>>&)>& chunk) {
  const std::size_t d = static_cast<std::size_t>(side.dim());
  double* m = side.shared_matrix().data();
  const bool upper = side.uses_upper_triangle();
  std::vector<std::span<double>> group;
  std::size_t size = 0;
  for (std::size_t c = 0; c < d; ++c) {
    const std::size_t lo = upper ? 0 : c + 1, hi = upper ? c : d;
    if (hi == lo) continue;
    if (!group.empty() && size + (hi - lo) > kChunk) {
      chunk(group);
      group.clear();
      size = 0;
    }
    group.emplace_back(m + c * d + lo, hi - lo);
    size += hi - lo;
  }
  if (!group.empty()) chunk(group);
}

// A node between two ranks: a header (present, has one) and, when present, the state and the
// triangle of each set that has samples (the other is 0 on both sides).
void send_node(const Team& team, int to, std::optional<StatisticsPair>& node) {
  const double present = node ? 1.0 : 0.0;
  team.send(to, {&present, 1});
  if (!node) return;
  const std::vector<double> state = SufficientStatistics::pair_state(node->first, node->second);
  team.send(to, state);
  std::vector<double> buffer;
  for (SufficientStatistics* side : {&node->first, &node->second}) {
    if (side->count() == 0) continue;
    for_each_chunk(*side, [&](const std::vector<std::span<double>>& group) {
      buffer.clear();
      for (const std::span<double> column : group)
        buffer.insert(buffer.end(), column.begin(), column.end());
      team.send(to, buffer);
    });
  }
  node.reset();
}

std::optional<StatisticsPair> receive_node(const Team& team, int from, int dim,
                                           const StatisticsOptions& options) {
  double present = 0.0;
  team.receive(from, {&present, 1});
  if (present == 0.0) return std::nullopt;
  std::optional<StatisticsPair> node(SufficientStatistics::make_pair(dim, options));
  std::vector<double> state(SufficientStatistics::pair_state_size(dim));
  team.receive(from, state);
  SufficientStatistics::restore_pair_state(node->first, node->second, state);
  std::vector<double> buffer;
  for (SufficientStatistics* side : {&node->first, &node->second}) {
    if (side->count() == 0) continue;
    for_each_chunk(*side, [&](const std::vector<std::span<double>>& group) {
      std::size_t size = 0;
      for (const std::span<double> column : group) size += column.size();
      buffer.resize(size);
      team.receive(from, buffer);
      std::size_t at = 0;
      for (const std::span<double> column : group) {
        std::copy_n(buffer.begin() + static_cast<std::ptrdiff_t>(at), column.size(),
                    column.begin());
        at += column.size();
      }
    });
  }
  return node;
}

struct Reduction {
  int flights, dim;
  const StatisticsOptions& options;
  const Team& team;
  const std::function<std::optional<StatisticsPair>(int, int)>& local;
  std::vector<int> owner;  // rank of each flight

  // Node [lo, hi) on the rank of flight lo; nullopt on the others.
  std::optional<StatisticsPair> node(int lo, int hi) {
    const int me = team.rank();
    if (owner[lo] == owner[hi - 1]) return owner[lo] == me ? local(lo, hi) : std::nullopt;
    const int mid = flight_tree_split(lo, hi);
    std::optional<StatisticsPair> left = node(lo, mid);
    std::optional<StatisticsPair> right = node(mid, hi);
    const int left_rank = owner[lo], right_rank = owner[mid];
    if (left_rank != right_rank) {
      if (me == right_rank) send_node(team, left_rank, right);
      if (me == left_rank) right = receive_node(team, right_rank, dim, options);
    }
    if (me != left_rank) return std::nullopt;
    merge_nodes(left, right);
    return left;
  }
};

}  // namespace

std::optional<StatisticsPair> reduce_flight_tree(
    int flights, int dim, const StatisticsOptions& options, const Team& team,
    const std::function<std::optional<StatisticsPair>(int lo, int hi)>& local) {
  if (flights < 1) return std::nullopt;
  Reduction r{flights, dim, options, team, local, std::vector<int>(flights, 0)};
  for (int rank = 0; rank < team.size(); ++rank) {
    const auto [first, last] = team.share(flights, rank);
    for (int f = first; f < last; ++f) r.owner[f] = rank;
  }
  return r.node(0, flights);
}

}  // namespace forestpilot
