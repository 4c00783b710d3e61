#pragma once
/// \file
/// The MPI ranks a `runout pipeline run` under mpirun is spread over (docs/pipelines.md,
/// "Ensembles on MPI"). MPI is used here only; the pipeline library sees a ProcessGroup.

#include <memory>
#include <string>
#include <utility>

#include "runout/pipeline/pipeline.hpp"

namespace runout::app {

/// True when this build can spread work over MPI ranks.
bool mpi_built();

/// MPI_COMM_WORLD, initialised for the process's lifetime.
class MpiProcesses final : public pipeline::ProcessGroup {
 public:
  /// The ranks when the process was started by mpirun (or another MPI launcher); nullptr when
  /// it was not, or the build has no MPI: a plain run never initialises MPI.
  static std::unique_ptr<MpiProcesses> start_if_launched(int& argc, char**& argv);
  ~MpiProcesses() override;
  MpiProcesses(const MpiProcesses&) = delete;
  MpiProcesses& operator=(const MpiProcesses&) = delete;
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  std::string run_id() const override { return run_id_; }
  void leave_without_finalize() override { finalize_ = false; }
  /// Stops every rank with `exit_code` (an error on one rank would leave the others waiting).
  [[noreturn]] void abort(int exit_code) const;

 private:
  MpiProcesses(int rank, int size, std::string run_id) : rank_(rank), size_(size), run_id_(std::move(run_id)) {}
  int rank_ = 0, size_ = 1;
  std::string run_id_;
  bool finalize_ = true;
};

}  // namespace runout::app
