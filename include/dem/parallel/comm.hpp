#pragma once
/// The communicator and the collectives the library uses. This folder (parallel/) is the ONLY
/// place that includes <mpi.h> (in its .cpp files; CI checks it): kernels stay rank-agnostic.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dem/core/fixed_sum.hpp"

namespace dem {

/// RAII MPI_Init / MPI_Finalize (and MPI_Abort on an uncaught error in main, see run_main).
class MpiEnv {
 public:
  MpiEnv(int& argc, char**& argv);
  ~MpiEnv();
  MpiEnv(const MpiEnv&) = delete;
  MpiEnv& operator=(const MpiEnv&) = delete;
};

class Comm {
 public:
  /// MPI_COMM_WORLD.
  static Comm world();
  /// A communicator of one process (serial tools and unit tests that need a Comm).
  static Comm self();

  int rank() const;
  int size() const;
  bool is_master() const { return rank() == 0; }
  /// MPI_Comm_split (calibration runs several simulations at once on sub-communicators).
  Comm split(int color, int key) const;
  void barrier() const;
  [[noreturn]] void abort(int code) const;

  double max(double x) const;
  double min(double x) const;
  long sum(long x) const;
  long max(long x) const;
  std::vector<long> sum(const std::vector<long>& x) const;
  std::vector<double> max(const std::vector<double>& x) const;
  /// Exact all-reduce of fixed-point sums (independent of the partition).
  std::vector<FixedSum> sum(const std::vector<FixedSum>& x) const;
  /// Exact reduce to root of fixed-point sums and max of doubles, in ONE message (wall sync).
  void reduce_sync(FixedSum* sums, int nsum, double* maxes, int nmax, int root = 0) const;
  void bcast(void* data, std::size_t bytes, int root = 0) const;
  template <class T>
  void bcast_vector(std::vector<T>& v, int root = 0) const {
    std::uint64_t n = v.size();
    bcast(&n, sizeof n, root);
    v.resize(n);
    if (n) bcast(v.data(), n * sizeof(T), root);
  }
  void bcast_string(std::string& s, int root = 0) const;
  /// Gather variable-size byte buffers to root (result empty elsewhere), in rank order.
  std::vector<std::vector<char>> gather_bytes(std::vector<char> mine, int root = 0) const;
  std::vector<long> allgather(long x) const;
  /// Personalised exchange with a symmetric set of peers: send[k] goes to peers[k]; returns what
  /// each peer sent, in the same order. Sizes are exchanged first.
  std::vector<std::vector<char>> exchange(const std::vector<int>& peers,
                                          const std::vector<std::vector<char>>& send) const;

  /// The MPI_Comm, as an opaque pointer (for parallel HDF5 inside parallel/).
  const void* native() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace dem
