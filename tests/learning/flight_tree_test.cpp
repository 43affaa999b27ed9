// Tests src/forestpilot/learning/flight_tree.cpp and RidgeTrainer::accumulate: one fixed order of
// the sums, whatever the number of ranks.
#include "forestpilot/learning/flight_tree.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "../support/thread_team.hpp"
#include "forestpilot/core/error.hpp"
#include "forestpilot/learning/trainer.hpp"
#include "test_data.hpp"

namespace forestpilot {
namespace {

constexpr int kDim = 15;
constexpr int kPerFlight = 40;

// flight f's samples; flights in `empty` have none
struct Flights {
  testing::Samples data;
  std::vector<bool> empty;
  int count() const { return static_cast<int>(empty.size()); }
  void add_to(StatisticsPair& leaf, int f) const {
    for (int i = f * kPerFlight; i < (f + 1) * kPerFlight; ++i) {
      const Eigen::VectorXf row = data.x.row(i).transpose();
      // every third sample held out, so that both sides of a leaf have data
      (i % 3 == 0 ? leaf.second : leaf.first).add({row.data(), kDim}, data.y[i]);
    }
  }
};

Flights make_flights(int count, std::vector<int> empty = {}) {
  Flights f{testing::make_samples(count * kPerFlight, kDim, 5), std::vector<bool>(count, false)};
  for (int e : empty) f.empty[e] = true;
  return f;
}

StatisticsOptions small_batches() {
  StatisticsOptions o;
  o.batch_size = 16;  // several batches per flight
  return o;
}

std::optional<StatisticsPair> stream(const Flights& flights, int lo, int hi) {
  FlightTree tree(kDim, small_batches(), lo);
  for (int f = lo; f < hi; ++f)
    if (!flights.empty[f]) flights.add_to(tree.flight(f), f);
  return tree.fold(hi);
}

// The tree of the definition, evaluated recursively.
std::optional<StatisticsPair> by_definition(const Flights& flights, int lo, int hi) {
  if (hi - lo == 1) {
    if (flights.empty[lo]) return std::nullopt;
    std::optional<StatisticsPair> leaf(SufficientStatistics::make_pair(kDim, small_batches()));
    flights.add_to(*leaf, lo);
    return leaf;
  }
  const int mid = flight_tree_split(lo, hi);
  auto left = by_definition(flights, lo, mid);
  auto right = by_definition(flights, mid, hi);
  merge_nodes(left, right);
  return left;
}

// bit for bit
void expect_identical(std::optional<StatisticsPair>& a, std::optional<StatisticsPair>& b) {
  ASSERT_EQ(a.has_value(), b.has_value());
  if (!a) return;
  const auto sa = SufficientStatistics::pair_state(a->first, a->second);
  const auto sb = SufficientStatistics::pair_state(b->first, b->second);
  ASSERT_EQ(sa.size(), sb.size());
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sa.size() * sizeof(double)), 0);
  const auto ma = a->first.shared_matrix(), mb = b->first.shared_matrix();
  EXPECT_EQ(std::memcmp(ma.data(), mb.data(), ma.size() * sizeof(double)), 0);
}

TEST(FlightTree, SplitsAtTheLargestPowerOfTwoBelowTheSize) {
  EXPECT_EQ(flight_tree_split(0, 2), 1);
  EXPECT_EQ(flight_tree_split(0, 3), 2);
  EXPECT_EQ(flight_tree_split(0, 4), 2);
  EXPECT_EQ(flight_tree_split(0, 5), 4);
  EXPECT_EQ(flight_tree_split(0, 8), 4);
  EXPECT_EQ(flight_tree_split(0, 9), 8);
  EXPECT_EQ(flight_tree_split(3, 10), 7);
}

TEST(FlightTree, StreamingFoldsTheTreeOfTheDefinition) {
  for (int n = 1; n <= 9; ++n) {
    SCOPED_TRACE(::testing::Message() << "flights: " << n);
    const Flights flights =
        make_flights(n, n > 3 ? std::vector<int>{1, n - 1} : std::vector<int>{});
    auto streamed = stream(flights, 0, n);
    auto defined = by_definition(flights, 0, n);
    expect_identical(streamed, defined);
    ASSERT_TRUE(streamed.has_value());
    std::int64_t expected = 0;
    for (int f = 0; f < n; ++f) expected += flights.empty[f] ? 0 : kPerFlight;
    EXPECT_EQ(streamed->first.count() + streamed->second.count(), expected);
  }
}

TEST(FlightTree, TheOrderOfTheSumsChangesTheBits) {
  // why the tree is fixed: the sequential sum of the same leaves differs in the last bits
  const Flights flights = make_flights(5);
  auto tree = stream(flights, 0, 5);
  std::optional<StatisticsPair> sequential;
  for (int f = 0; f < 5; ++f) {
    std::optional<StatisticsPair> leaf(SufficientStatistics::make_pair(kDim, small_batches()));
    flights.add_to(*leaf, f);
    merge_nodes(sequential, leaf);
  }
  const auto a = tree->first.shared_matrix(), b = sequential->first.shared_matrix();
  EXPECT_NE(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  EXPECT_NEAR(tree->first.gram(0, 1), sequential->first.gram(0, 1),
              1e-9 * std::abs(tree->first.gram(0, 1)));
}

TEST(FlightTree, AnyNumberOfRanksGivesTheOneProcessStatisticsBitForBit) {
  const Flights flights = make_flights(11, {0, 6});
  auto one = stream(flights, 0, flights.count());
  for (int ranks = 1; ranks <= 5; ++ranks) {
    SCOPED_TRACE(::testing::Message() << "ranks: " << ranks);
    std::optional<StatisticsPair> root;
    std::vector<int> streamed(ranks, 0);
    testing::run_thread_team(ranks, [&](const Team& team) {
      auto mine =
          reduce_flight_tree(flights.count(), kDim, small_batches(), team, [&](int lo, int hi) {
            // only this rank's flights
            const auto [first, last] = team.share(flights.count());
            EXPECT_GE(lo, first);
            EXPECT_LE(hi, last);
            streamed[team.rank()] += hi - lo;
            return stream(flights, lo, hi);
          });
      if (team.leader())
        root = std::move(mine);
      else
        EXPECT_FALSE(mine.has_value());
    });
    expect_identical(root, one);
    for (int r = 0; r < ranks; ++r) EXPECT_GT(streamed[r], 0) << "rank " << r << " did no work";
  }
}

TEST(FlightTree, NodesWithOneSetGoBetweenRanksBitForBit) {
  // flight 1 is all held out, the others all training: nodes with one set or both; at d = 1600 a
  // triangle goes in two messages
  constexpr int kD = 1600, kPer = 24, kCount = 3;
  const auto data = testing::make_samples(kCount * kPer, kD, 9);
  const auto stream_flights = [&](int lo, int hi) {
    FlightTree tree(kD, small_batches(), lo);
    for (int f = lo; f < hi; ++f)
      for (int i = f * kPer; i < (f + 1) * kPer; ++i) {
        const Eigen::VectorXf row = data.x.row(i).transpose();
        StatisticsPair& leaf = tree.flight(f);
        (f == 1 ? leaf.second : leaf.first).add({row.data(), kD}, data.y[i]);
      }
    return tree.fold(hi);
  };
  auto one = stream_flights(0, kCount);
  ASSERT_TRUE(one.has_value());
  EXPECT_EQ(one->second.count(), kPer);
  for (int ranks = 2; ranks <= 3; ++ranks) {
    SCOPED_TRACE(::testing::Message() << "ranks: " << ranks);
    std::optional<StatisticsPair> root;
    testing::run_thread_team(ranks, [&](const Team& team) {
      auto mine = reduce_flight_tree(kCount, kD, small_batches(), team, stream_flights);
      if (team.leader()) root = std::move(mine);
    });
    expect_identical(root, one);
  }
}

TEST(RidgeTrainer, ThreeRanksTrainTheOneProcessModelBitForBit) {
  const int flights = 7, per = 60;
  const auto data = testing::make_samples(flights * per, 15, 21, 0.3);
  std::vector<FlightInfo> infos;
  for (int f = 0; f < flights; ++f) {
    std::string name = "f";
    name += std::to_string(f);
    infos.push_back({name, per});
  }
  auto add_flights = [&](RidgeTrainer& trainer, int first, int last) {
    for (int i = first * per; i < last * per; ++i) {
      const Eigen::VectorXf row = data.x.row(i).transpose();
      trainer.add(i / per, {row.data(), 15}, data.y[i]);
    }
  };
  RidgeTrainer alone(testing::small_layout(), infos);
  add_flights(alone, 0, flights);
  const TrainingResult expected = alone.finish();
  std::optional<TrainingResult> got;
  testing::run_thread_team(3, [&](const Team& team) {
    RidgeTrainer trainer(testing::small_layout(), infos);
    trainer.accumulate(team, [&](int first, int last) { add_flights(trainer, first, last); });
    if (team.leader()) got = trainer.finish();
  });
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->summary.samples, expected.summary.samples);
  EXPECT_EQ(got->summary.lambda, expected.summary.lambda);
  ASSERT_EQ(got->model.weights.size(), expected.model.weights.size());
  EXPECT_EQ(std::memcmp(got->model.weights.data(), expected.model.weights.data(),
                        expected.model.weights.size() * sizeof(double)),
            0);
  EXPECT_EQ(got->model.bias, expected.model.bias);
}

TEST(FlightTree, AFlightThatComesBackIsAClearError) {
  FlightTree tree(kDim, small_batches(), 0);
  tree.flight(2);
  try {
    tree.flight(1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("flight 2 comes after samples of flight 3"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace forestpilot
