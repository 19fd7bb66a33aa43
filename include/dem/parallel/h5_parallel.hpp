#pragma once
/// Collective parallel-HDF5 output (MPI-IO driver): every rank writes its rows of a dataset in one
/// collective call, rows concatenated in rank order. Used for checkpoints, so that writing scales
/// with the rank count. Metadata operations (datasets, attributes) are collective: every rank
/// calls them with the same arguments. A write that fails on one rank (a full device reports to
/// the rank whose write failed) throws on every rank together, so that none is left waiting in
/// the next collective call.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dem/parallel/comm.hpp"

namespace dem {

class ParallelH5Writer {
 public:
  /// Collective create (truncate).
  ParallelH5Writer(const Comm& comm, const std::string& path);
  ~ParallelH5Writer();
  ParallelH5Writer(const ParallelH5Writer&) = delete;
  ParallelH5Writer& operator=(const ParallelH5Writer&) = delete;

  void write_rows(const std::string& name, const std::vector<double>& local, int cols);
  void write_rows(const std::string& name, const std::vector<std::int64_t>& local, int cols);
  void write_rows(const std::string& name, const std::vector<std::uint8_t>& local, int cols);
  /// Attributes on the root group (same value on every rank).
  void attr(const std::string& name, const std::string& value);
  void attr(const std::string& name, double value);
  void attr(const std::string& name, long value);
  void close();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dem
