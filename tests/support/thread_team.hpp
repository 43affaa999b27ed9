// A Team (core/team.hpp) of threads in one process, for tests: what the ranks of an MPI job do,
// without MPI. run_thread_team(n, body) runs body(team) on n threads, one per rank, and rethrows
// the first exception after all of them ended.
#pragma once

#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "forestpilot/core/team.hpp"

namespace forestpilot::testing {

class ThreadHub {
 public:
  explicit ThreadHub(int size) : size_(size) {}
  int size() const { return size_; }

  void put(int from, int to, std::vector<double> values) {
    std::lock_guard<std::mutex> lock(mutex_);
    mail_[{from, to}].push_back(std::move(values));
    cv_.notify_all();
  }
  std::vector<double> take(int from, int to) {
    std::unique_lock<std::mutex> lock(mutex_);
    auto& box = mail_[{from, to}];
    cv_.wait(lock, [&] { return !box.empty(); });
    std::vector<double> v = std::move(box.front());
    box.pop_front();
    return v;
  }
  void put_text(int from, int to, std::string text) {
    std::lock_guard<std::mutex> lock(mutex_);
    texts_[{from, to}].push_back(std::move(text));
    cv_.notify_all();
  }
  std::string take_text(int from, int to) {
    std::unique_lock<std::mutex> lock(mutex_);
    auto& box = texts_[{from, to}];
    cv_.wait(lock, [&] { return !box.empty(); });
    std::string t = std::move(box.front());
    box.pop_front();
    return t;
  }
  void barrier() {
    std::unique_lock<std::mutex> lock(mutex_);
    const long generation = generation_;
    if (++arrived_ == size_) {
      arrived_ = 0;
      ++generation_;
      cv_.notify_all();
      return;
    }
    cv_.wait(lock, [&] { return generation_ != generation; });
  }

 private:
  int size_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::pair<int, int>, std::deque<std::vector<double>>> mail_;
  std::map<std::pair<int, int>, std::deque<std::string>> texts_;
  int arrived_ = 0;
  long generation_ = 0;
};

class ThreadTeam final : public Team {
 public:
  ThreadTeam(ThreadHub& hub, int rank) : hub_(hub), rank_(rank) {}
  int rank() const override { return rank_; }
  int size() const override { return hub_.size(); }
  void barrier() const override { hub_.barrier(); }
  void broadcast(std::string& text) const override {
    if (rank_ == 0) {
      for (int to = 1; to < size(); ++to) hub_.put_text(0, to, text);
    } else {
      text = hub_.take_text(0, rank_);
    }
  }
  std::vector<std::string> gather(const std::string& text) const override {
    if (rank_ != 0) {
      hub_.put_text(rank_, 0, text);
      return {};
    }
    std::vector<std::string> all = {text};
    for (int from = 1; from < size(); ++from) all.push_back(hub_.take_text(from, 0));
    return all;
  }
  void send(int to, std::span<const double> values) const override {
    hub_.put(rank_, to, {values.begin(), values.end()});
  }
  void receive(int from, std::span<double> values) const override {
    const std::vector<double> v = hub_.take(from, rank_);
    if (v.size() != values.size()) throw std::logic_error("thread team: message of another size");
    std::copy(v.begin(), v.end(), values.begin());
  }
  [[noreturn]] void abort(int) const override { std::abort(); }

 private:
  ThreadHub& hub_;
  int rank_;
};

inline void run_thread_team(int size, const std::function<void(const Team&)>& body) {
  ThreadHub hub(size);
  std::vector<std::exception_ptr> errors(size);
  std::vector<std::thread> threads;
  for (int r = 0; r < size; ++r)
    threads.emplace_back([&, r] {
      const ThreadTeam team(hub, r);
      try {
        body(team);
      } catch (...) {
        errors[r] = std::current_exception();
      }
    });
  for (auto& t : threads) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace forestpilot::testing
