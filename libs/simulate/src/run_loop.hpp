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
  /// The energy audit so far (summary.hpp's energy_audit): the samples checked and the worst
  /// excess of E_k over the work of gravity with its time, E_k and work [J, s, J, J].
  nlohmann::json audit = nlohmann::json::object();
  /// end_at_rest: the time the flow has been at rest since, in the run [s]; < 0: not at rest.
  double rest_since = -1.0;
};

/// Displacement figures of the soil from `start` (indexed by id): largest, mean, largest
/// horizontal [m].
nlohmann::json displacement_figures(const sph::Particles& p, const std::vector<sph::Vec3>& start);

/// The work gravity has done on the soil since `start` (indexed by id): the potential energy
/// its fall released, sum m g . (x - x0) [J].
double gravity_work(const sph::Particles& p, const std::vector<sph::Vec3>& start, const sph::Vec3& gravity);

/// The energy audit: the run checked against two conservation bounds. A mass started at rest
/// gains kinetic energy only from gravity, and every other force (friction, viscosity,
/// plasticity) takes energy out or stores it elastically: E_k(t) <= W_g(t), the work of gravity,
/// at every sample of the energy history. Allowed beyond it: 5% of W_g, plus 1% of the largest
/// release the scene allows (total mass x g x relief), for the elastic energy of the geostatic
/// start and the sampling. And no particle moves faster than free fall over the scene's relief,
/// sqrt(2 g H), H from the highest start to the bottom of the domain. (A DEM with a 500 m step
/// had thrown a particle 202 m up at 126 m/s and ended with E_k = 1.52 W_g, silently.)
/// The allowance beyond 1.05 W_g: 1% of total mass x g x relief [J].
double energy_audit_allowance(const Scene& scene);
/// Adds one sample (t [s], E_k [J], W_g [J]) to the running audit `audit`.
void audit_sample(nlohmann::json& audit, double time, double kinetic, double work, double allowance);
/// The audit's figures for simulate.json, from the running audit and the energy history's
/// largest speeds, with a warning in `log` for each bound broken.
nlohmann::json energy_audit(const nlohmann::json& audit, const nlohmann::json& energy, const Scene& scene, core::Log& log);

/// One run of a scene, from its work folder to the solver at the end time.
class SimulationRun {
 public:
  /// \param identity the configuration, and under "inputs" the digests of the input files, that
  /// a checkpoint must match to be resumed.
  SimulationRun(const SceneSettings& settings, Scene& scene, const nlohmann::json& identity, int threads, core::Log& log,
                std::string where);
  /// Opens the work folder: resumes the checkpoint found there if it is of this configuration
  /// and these input files, resume is on and `start_over` is not asked for, else starts afresh
  /// (with a line saying why where the input files changed).
  /// \throws ConfigError for a checkpoint of another configuration.
  void open_work_folder(bool start_over);
  /// Relaxes (unless a resumed run is past it) and runs to the end time, writing each snapshot
  /// into the work folder. Returns the solver at the end.
  std::unique_ptr<sph::Solver> run();
  /// Stages `name` of the work folder in `folder`, linked, not moved: a run killed while
  /// publishing resumes at the end and publishes again.
  void stage_from_work(core::OutputFolder& folder, const std::string& name) const;

  const Progress& progress() const { return progress_; }
  Progress& progress() { return progress_; }
  const std::vector<double>& snapshot_times() const { return snapshot_times_; }
  /// Whether the VTK files are written in world coordinates (the vtk_frame option).
  bool vtk_world() const { return settings_.vtk_world; }
  static std::string snapshot_name(std::size_t k);
  int threads() const { return threads_; }
  bool resumed() const { return resumed_from_.has_value(); }
  /// Simulated time the run resumed from, counted from the start of the relaxation [s].
  std::optional<double> resumed_from() const { return resumed_from_; }
  double stepping_seconds() const { return stepping_seconds_; }
  /// end_at_rest: the time the run ended at rest [s], or none (it ran to end_time_s).
  std::optional<double> ended_at_rest() const { return ended_at_rest_; }
  std::uint64_t steps() const { return steps_; }

 private:
  /// Steps `solver` to `target` [s] of its phase, checkpointing on the wall-clock interval.
  void advance(sph::Solver& solver, double target, double offset, const char* phase);
  void check_step(const sph::Solver& solver, double remaining, const char* phase) const;
  /// end_at_rest: whether the flow, after this step of the run, has been at rest for rest_hold_s.
  bool rest_held(const sph::SolverStatus& status);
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
  /// What the audit allows beyond the work of gravity: 1% of the largest release the scene can
  /// make, total mass x g x relief [J] (summary.hpp, energy_audit).
  double audit_allowance_ = 0.0;
  std::optional<sph::SolverState> resumed_state_;
  std::optional<double> resumed_from_;
  std::vector<double> snapshot_times_;
  std::optional<core::ProgressReporter> reporter_;
  std::chrono::steady_clock::time_point last_checkpoint_;
  double last_checkpoint_time_ = -1.0;  ///< [s] of simulated time; < 0: none
  double stepping_seconds_ = 0.0, first_dt_ = 0.0;
  std::uint64_t steps_ = 0;
  double peak_energy_ = 0.0;  ///< the run's peak kinetic energy so far [J] (end_at_rest)
  std::optional<double> ended_at_rest_;
  sph::Particles released_;  ///< the soil at the start of the run phase
};

/// The quantities the soil particles' models derive (dilatancy: m_s, K's, N, tan psi, sigma_e...),
/// one array per name over all solver particles; particles whose model lacks a name get 0.
std::vector<std::pair<std::string, std::vector<double>>> derived_fields(const sph::Particles& p,
                                                                        const std::vector<const material::ConstitutiveModel*>& models);

}  // namespace runout::simulate
