#include "forestpilot/cluster/mpi_team.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>
#include <thread>

#include "forestpilot/core/error.hpp"

namespace forestpilot {
namespace {

// the largest message MPI's int count takes in one piece, in doubles
constexpr std::size_t kPiece = std::numeric_limits<int>::max() / 2;

void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw Error(std::string("MPI: ") + what + " failed: " + std::string(text, length) +
              "; check that every rank is alive (mpirun's messages name the one that ended)");
}

// Waits for `request` without holding a core: a rank waiting for others (rank 0 solving, the
// slowest rank still flying) sleeps between tests instead of spinning as MPI's blocking calls do,
// so that ranks sharing cores with it keep them. Only small messages wait this way; bulk data
// moves with blocking calls once both sides are ready.
void wait_patiently(MPI_Request& request, const char* what) {
  for (;;) {
    int done = 0;
    check(MPI_Test(&request, &done, MPI_STATUS_IGNORE), what);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

class MpiTeam final : public Team {
 public:
  MpiTeam() {
    int provided = 0;
    check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    // errors come back as codes (and become forestpilot::Error) instead of ending the process
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
  ~MpiTeam() override {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) MPI_Finalize();
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void barrier() const override {
    MPI_Request request;
    check(MPI_Ibarrier(MPI_COMM_WORLD, &request), "MPI_Ibarrier");
    wait_patiently(request, "MPI_Ibarrier");
  }

  void broadcast(std::string& text) const override {
    unsigned long long length = text.size();
    MPI_Request request;
    check(MPI_Ibcast(&length, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD, &request),
          "MPI_Ibcast");
    wait_patiently(request, "MPI_Ibcast");
    text.resize(length);
    for (std::size_t at = 0; at < length; at += kPiece) {
      const int n = static_cast<int>(std::min<std::size_t>(kPiece, length - at));
      check(MPI_Bcast(text.data() + at, n, MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Bcast");
    }
  }

  std::vector<std::string> gather(const std::string& text) const override {
    // rank by rank through rank 0: texts are results of flights (kilobytes to megabytes)
    barrier();
    std::vector<std::string> all;
    if (rank_ != 0) {
      unsigned long long length = text.size();
      check(MPI_Send(&length, 1, MPI_UNSIGNED_LONG_LONG, 0, kGatherTag, MPI_COMM_WORLD),
            "MPI_Send");
      send_bytes(0, text.data(), text.size());
      return all;
    }
    all.push_back(text);
    for (int from = 1; from < size_; ++from) {
      unsigned long long length = 0;
      check(MPI_Recv(&length, 1, MPI_UNSIGNED_LONG_LONG, from, kGatherTag, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE),
            "MPI_Recv");
      std::string part(length, '\0');
      receive_bytes(from, part.data(), part.size());
      all.push_back(std::move(part));
    }
    return all;
  }

  // (one message at least, so that an empty send meets its receive)
  void send(int to, std::span<const double> values) const override {
    std::size_t at = 0;
    do {
      const int n = static_cast<int>(std::min<std::size_t>(kPiece, values.size() - at));
      check(MPI_Send(values.data() + at, n, MPI_DOUBLE, to, kDataTag, MPI_COMM_WORLD), "MPI_Send");
      at += static_cast<std::size_t>(n);
    } while (at < values.size());
  }

  void receive(int from, std::span<double> values) const override {
    if (values.size() == 1) {  // a header: the sender may still be computing what follows
      MPI_Request request;
      check(MPI_Irecv(values.data(), 1, MPI_DOUBLE, from, kDataTag, MPI_COMM_WORLD, &request),
            "MPI_Irecv");
      wait_patiently(request, "MPI_Irecv");
      return;
    }
    std::size_t at = 0;
    do {
      const int n = static_cast<int>(std::min<std::size_t>(kPiece, values.size() - at));
      check(MPI_Recv(values.data() + at, n, MPI_DOUBLE, from, kDataTag, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE),
            "MPI_Recv");
      at += static_cast<std::size_t>(n);
    } while (at < values.size());
  }

  [[noreturn]] void abort(int code) const override {
    MPI_Abort(MPI_COMM_WORLD, code);
    std::exit(code);
  }

 private:
  static constexpr int kGatherTag = 1;
  static constexpr int kDataTag = 2;

  void send_bytes(int to, const char* data, std::size_t length) const {
    for (std::size_t at = 0; at < length; at += kPiece) {
      const int n = static_cast<int>(std::min<std::size_t>(kPiece, length - at));
      check(MPI_Send(data + at, n, MPI_CHAR, to, kGatherTag, MPI_COMM_WORLD), "MPI_Send");
    }
  }
  void receive_bytes(int from, char* data, std::size_t length) const {
    for (std::size_t at = 0; at < length; at += kPiece) {
      const int n = static_cast<int>(std::min<std::size_t>(kPiece, length - at));
      check(MPI_Recv(data + at, n, MPI_CHAR, from, kGatherTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
    }
  }

  int rank_ = 0;
  int size_ = 1;
};

}  // namespace

bool launched_by_mpi() {
  for (const char* variable : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(variable) != nullptr) return true;
  return false;
}

const Team& process_team() {
  if (!launched_by_mpi()) return solo_team();
  static const MpiTeam team;  // finalized when the program ends
  return team;
}

}  // namespace forestpilot
