#include "process_group.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>

#ifdef RUNOUT_HAVE_MPI
#include <mpi.h>
#endif

namespace runout::app {

bool mpi_built() {
#ifdef RUNOUT_HAVE_MPI
  return true;
#else
  return false;
#endif
}

std::unique_ptr<MpiProcesses> MpiProcesses::start_if_launched(int& argc, char**& argv) {
#ifdef RUNOUT_HAVE_MPI
  // Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE, PMIx launchers (srun, prun) PMIX_RANK, MPICH's PMI_SIZE.
  if (std::getenv("OMPI_COMM_WORLD_SIZE") == nullptr && std::getenv("PMIX_RANK") == nullptr && std::getenv("PMI_SIZE") == nullptr)
    return nullptr;
  // Only the main thread calls MPI; the solver's OpenMP threads never do.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  // The run's name, rank 0's, sent to all: the one message of the run (the ranks then work
  // together through files, so that one that dies stops no other).
  char run_id[17] = {};
  if (rank == 0) {
    std::random_device entropy;
    const auto now = static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
    const std::uint64_t id = now ^ (static_cast<std::uint64_t>(entropy()) << 32) ^ entropy() ^ static_cast<std::uint64_t>(getpid());
    std::snprintf(run_id, sizeof run_id, "%016llx", static_cast<unsigned long long>(id));
  }
  MPI_Bcast(run_id, sizeof run_id, MPI_CHAR, 0, MPI_COMM_WORLD);
  return std::unique_ptr<MpiProcesses>(new MpiProcesses(rank, size, run_id));
#else
  (void)argc;
  (void)argv;
  return nullptr;
#endif
}

MpiProcesses::~MpiProcesses() {
#ifdef RUNOUT_HAVE_MPI
  if (finalize_) MPI_Finalize();
#endif
}

void MpiProcesses::abort(int exit_code) const {
#ifdef RUNOUT_HAVE_MPI
  MPI_Abort(MPI_COMM_WORLD, exit_code);
#endif
  std::exit(exit_code);
}

}  // namespace runout::app
