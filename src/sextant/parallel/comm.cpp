#include "sextant/parallel/comm.hpp"

#include <cstdlib>

#ifdef SEXTANT_HAVE_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace sextant {
namespace {
Comm g_world;
bool g_initialised = false;
}  // namespace

Comm& Comm::world() { return g_world; }

bool Comm::built_with_mpi() {
#ifdef SEXTANT_HAVE_MPI
  return true;
#else
  return false;
#endif
}

void Comm::init(int* argc, char*** argv) {
#ifdef SEXTANT_HAVE_MPI
  // Only under a launcher: a singleton MPI_Init would start a daemon (OpenMPI's orted)
  // for every plain `sextant config` or `sextant run`.
  bool launched = false;
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) launched = true;
  if (!launched) return;
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_world.rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &g_world.size_);
  g_initialised = true;
#else
  (void)argc;
  (void)argv;
#endif
}

void Comm::finalize() {
#ifdef SEXTANT_HAVE_MPI
  if (g_initialised) MPI_Finalize();
  g_initialised = false;
#endif
}

std::pair<std::size_t, std::size_t> Comm::block_of(std::size_t n, int r) const {
  const std::size_t s = static_cast<std::size_t>(size_), q = n / s, rem = n % s;
  const std::size_t ru = static_cast<std::size_t>(r);
  const std::size_t first = ru * q + std::min(ru, rem);
  return {first, first + q + (ru < rem ? 1 : 0)};
}

#ifdef SEXTANT_HAVE_MPI
namespace {
template <class T>
void gather_blocks(const Comm& c, std::vector<T>& v, MPI_Datatype type) {
  if (c.size() == 1) return;
  std::vector<int> counts(static_cast<std::size_t>(c.size())), displs(counts.size());
  for (int r = 0; r < c.size(); ++r) {
    const auto [a, b] = c.block_of(v.size(), r);
    counts[static_cast<std::size_t>(r)] = static_cast<int>(b - a);
    displs[static_cast<std::size_t>(r)] = static_cast<int>(a);
  }
  MPI_Allgatherv(MPI_IN_PLACE, 0, type, v.data(), counts.data(), displs.data(), type, MPI_COMM_WORLD);
}
}  // namespace
void Comm::allgather_blocks(std::vector<double>& v) const { gather_blocks(*this, v, MPI_DOUBLE); }
void Comm::allgather_blocks(std::vector<uint8_t>& v) const { gather_blocks(*this, v, MPI_UINT8_T); }
void Comm::allgather_blocks(std::vector<int64_t>& v) const { gather_blocks(*this, v, MPI_INT64_T); }
void Comm::allgather_blocks(std::vector<int32_t>& v) const { gather_blocks(*this, v, MPI_INT32_T); }
void Comm::allreduce_sum(std::vector<double>& v) const {
  if (size_ == 1 || v.empty()) return;
  // Gather every rank's vector and add them in rank order, so every rank gets the
  // same bits (MPI_Allreduce leaves the order to the implementation).
  std::vector<double> all(v.size() * static_cast<std::size_t>(size_));
  MPI_Allgather(v.data(), static_cast<int>(v.size()), MPI_DOUBLE, all.data(), static_cast<int>(v.size()), MPI_DOUBLE,
                MPI_COMM_WORLD);
  for (std::size_t i = 0; i < v.size(); ++i) {
    double s = 0.0;
    for (int r = 0; r < size_; ++r) s += all[static_cast<std::size_t>(r) * v.size() + i];
    v[i] = s;
  }
}
int Comm::allreduce_max(int v) const {
  if (size_ == 1) return v;
  int out = v;
  MPI_Allreduce(&v, &out, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return out;
}
void Comm::broadcast(std::string& s, int root) const {
  if (size_ == 1) return;
  unsigned long long n = s.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, MPI_COMM_WORLD);
  s.resize(n);
  if (n) MPI_Bcast(s.data(), static_cast<int>(n), MPI_CHAR, root, MPI_COMM_WORLD);
}
#else
void Comm::allgather_blocks(std::vector<double>&) const {}
void Comm::allgather_blocks(std::vector<uint8_t>&) const {}
void Comm::allgather_blocks(std::vector<int64_t>&) const {}
void Comm::allgather_blocks(std::vector<int32_t>&) const {}
void Comm::allreduce_sum(std::vector<double>&) const {}
int Comm::allreduce_max(int v) const { return v; }
void Comm::broadcast(std::string&, int) const {}
#endif
}  // namespace sextant
