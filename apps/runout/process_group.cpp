#include "process_group.hpp"

#include <cstdlib>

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
  return std::unique_ptr<MpiProcesses>(new MpiProcesses(rank, size));
#else
  (void)argc;
  (void)argv;
  return nullptr;
#endif
}

MpiProcesses::~MpiProcesses() {
#ifdef RUNOUT_HAVE_MPI
  MPI_Finalize();
#endif
}

bool MpiProcesses::all_succeeded(bool mine) const {
#ifdef RUNOUT_HAVE_MPI
  int local = mine ? 1 : 0, all = 0;
  MPI_Allreduce(&local, &all, 1, MPI_INT, MPI_LAND, MPI_COMM_WORLD);
  return all != 0;
#else
  return mine;
#endif
}

void MpiProcesses::abort(int exit_code) const {
#ifdef RUNOUT_HAVE_MPI
  MPI_Abort(MPI_COMM_WORLD, exit_code);
#endif
  std::exit(exit_code);
}

}  // namespace runout::app
