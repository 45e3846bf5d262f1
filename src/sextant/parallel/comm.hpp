#pragma once
// The process group a run is spread over: MPI ranks when built with MPI (SEXTANT_MPI)
// and started by mpirun, otherwise one process. Everything here is a no-op for one
// rank, so the same code runs with and without MPI.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sextant {
class Comm {
 public:
  /// The world communicator (after init()).
  static Comm& world();
  /// MPI_Init_thread (SERIALIZED: calls come from inside `omp single`) when built with
  /// MPI; safe to call without mpirun (one rank).
  static void init(int* argc, char*** argv);
  static void finalize();
  static bool built_with_mpi();

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }
  /// This rank's contiguous block [first, last) of n items (ranks in order).
  std::pair<std::size_t, std::size_t> block(std::size_t n) const { return block_of(n, rank_); }
  std::pair<std::size_t, std::size_t> block_of(std::size_t n, int r) const;
  /// Every rank's block of `v` (size n, blocks as block_of) made complete on all ranks.
  void allgather_blocks(std::vector<double>& v) const;
  void allgather_blocks(std::vector<uint8_t>& v) const;
  void allgather_blocks(std::vector<int64_t>& v) const;
  void allgather_blocks(std::vector<int32_t>& v) const;
  /// Element-wise sum over ranks (in rank order: the same on every rank).
  void allreduce_sum(std::vector<double>& v) const;
  int allreduce_max(int v) const;
  /// The string of rank `root` on every rank.
  void broadcast(std::string& s, int root) const;

 private:
  int rank_ = 0, size_ = 1;
};
}  // namespace sextant
