// The processes of one run: a single process (solo_team()) or the ranks of an MPI job
// (cluster/mpi_team.hpp), behind one interface so that no layer below apps/ links MPI.
//
//     const Team& team = ...;               // solo_team() unless the run was started by mpirun
//     auto [first, last] = team.share(n);   // this rank's contiguous part of n work items
//     std::vector<std::string> all = team.gather(my_results_json);   // rank 0 gets every part
//
// Every rank calls the same collective operations (barrier, broadcast, gather) in the same order;
// send() and receive() pair up between two ranks. A rank that fails ends the whole job (the
// command line calls abort(), cluster/mpi_team.hpp), so no rank waits forever for a dead one.
#pragma once

#include <span>
#include <string>
#include <utility>
#include <vector>

namespace forestpilot {

class Team {
 public:
  virtual ~Team() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  bool leader() const { return rank() == 0; }

  virtual void barrier() const = 0;
  // Rank 0's `text` on every rank.
  virtual void broadcast(std::string& text) const = 0;
  // Every rank's `text`, in rank order, on rank 0; an empty vector on the others.
  virtual std::vector<std::string> gather(const std::string& text) const = 0;
  // Numbers between two ranks; the receiver knows how many. A receive of one number (a header)
  // may wait long for its sender without holding a core; larger ones follow a header.
  virtual void send(int to, std::span<const double> values) const = 0;
  virtual void receive(int from, std::span<double> values) const = 0;
  // Ends every rank of the job with `code` (after this rank printed why).
  [[noreturn]] virtual void abort(int code) const = 0;

  // Items [first, last) of n for `rank` (default: this one): contiguous parts in rank order whose
  // sizes differ by at most one, so that results gathered in rank order are in item order.
  std::pair<int, int> share(int n) const { return share(n, rank()); }
  std::pair<int, int> share(int n, int of_rank) const {
    const int base = n / size(), extra = n % size();
    const int first = of_rank * base + (of_rank < extra ? of_rank : extra);
    return {first, first + base + (of_rank < extra ? 1 : 0)};
  }
};

// The team of one process: rank 0 of 1; collectives are the identity.
const Team& solo_team();

}  // namespace forestpilot
