#pragma once
/// \file
/// simulate's run: the work folder (a fresh run or the continuation of an interrupted one), the
/// dynamic relaxation, the run to the end time with its snapshots, checkpoints on the
/// wall-clock interval, progress, and the failures a run can meet, each with what is left to
/// resume from.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runout/core/log.hpp"
#include "runout/core/output_folder.hpp"
#include "runout/core/progress.hpp"
#include "runout/sph/solver.hpp"
#include "scene_assembly.hpp"

namespace runout::simulate {

/// Work folder inside the output folder: checkpoint, snapshots and log of a run in progress.
/// It survives a kill (that is what a resume reads) and is removed when the run completes.
constexpr const char* kWorkFolder = ".simulate-work";

/// The stage's checkpointed bookkeeping.
struct Progress {
  std::string phase = "relaxation";        ///< "relaxation" or "run"
  std::size_t next_snapshot = 0;
  nlohmann::json relaxation = nlohmann::json::object();  ///< figures of the finished relaxation
  nlohmann::json energy = nlohmann::json::array();       ///< [t, E_k, largest speed] of the run, about every end_time / 1000
};

/// Displacement figures of the soil from `start` (indexed by id): largest, mean, largest
/// horizontal [m].
nlohmann::json displacement_figures(const sph::Particles& p, const std::vector<sph::Vec3>& start);

/// One run of a scene, from its work folder to the solver at the end time.
class SimulationRun {
 public:
  /// \param identity the configuration that a checkpoint must match to be resumed.
  SimulationRun(const SceneSettings& settings, Scene& scene, const nlohmann::json& identity, int threads, core::Log& log,
                std::string where);
  /// Opens the work folder: resumes the checkpoint found there if it is of this configuration
  /// and resume is on, else starts afresh. \throws ConfigError for another run's checkpoint.
  void open_work_folder();
  /// Relaxes (unless a resumed run is past it) and runs to the end time, writing each snapshot
  /// into the work folder. Returns the solver at the end.
  std::unique_ptr<sph::Solver> run();
  /// Stages `name` of the work folder in `folder`, linked, not moved: a run killed while
  /// publishing resumes at the end and publishes again.
  void stage_from_work(core::OutputFolder& folder, const std::string& name) const;

  const Progress& progress() const { return progress_; }
  Progress& progress() { return progress_; }
  const std::vector<double>& snapshot_times() const { return snapshot_times_; }
  static std::string snapshot_name(std::size_t k);
  int threads() const { return threads_; }
  bool resumed() const { return resumed_from_.has_value(); }
  /// Simulated time the run resumed from, counted from the start of the relaxation [s].
  std::optional<double> resumed_from() const { return resumed_from_; }
  double stepping_seconds() const { return stepping_seconds_; }
  std::uint64_t steps() const { return steps_; }

 private:
  /// Steps `solver` to `target` [s] of its phase, checkpointing on the wall-clock interval.
  void advance(sph::Solver& solver, double target, double offset, const char* phase);
  void check_step(const sph::Solver& solver, double remaining, const char* phase) const;
  void write_checkpoint(const sph::Solver& solver);
  /// What a failure leaves to resume from, for its message.
  std::string checkpoint_note() const;
  /// Runs `write`; a failed write (a full disk) says what is left to resume from.
  template <typename TWrite>
  void with_checkpoint_note(TWrite&& write) const;
  void relax();
  std::unique_ptr<sph::Solver> make_solver(const sph::Particles& particles, const std::vector<const material::ConstitutiveModel*>& models,
                                           const sph::SolverSettings& settings) const;

  const SceneSettings& settings_;
  Scene& scene_;
  core::Log& log_;
  std::string where_;
  std::filesystem::path work_, checkpoint_path_;
  std::string fingerprint_;
  int threads_ = 1;
  Progress progress_;
  std::optional<sph::SolverState> resumed_state_;
  std::optional<double> resumed_from_;
  std::vector<double> snapshot_times_;
  std::optional<core::ProgressReporter> reporter_;
  std::chrono::steady_clock::time_point last_checkpoint_;
  double last_checkpoint_time_ = -1.0;  ///< [s] of simulated time; < 0: none
  double stepping_seconds_ = 0.0, first_dt_ = 0.0;
  std::uint64_t steps_ = 0;
  sph::Particles released_;  ///< the soil at the start of the run phase
};

/// The quantities the soil particles' models derive (dilatancy: m_s, K's, N, tan psi, sigma_e...),
/// one array per name over all solver particles; particles whose model lacks a name get 0.
std::vector<std::pair<std::string, std::vector<double>>> derived_fields(const sph::Particles& p,
                                                                        const std::vector<const material::ConstitutiveModel*>& models);

}  // namespace runout::simulate
