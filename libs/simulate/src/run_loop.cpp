#include "run_loop.hpp"

#include "runout/core/progress.hpp"
#include "runout/core/interrupt.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string_view>
#include <system_error>

#include "runout/core/error.hpp"
#include "runout/core/version.hpp"
#include "runout/simulate/solver_files.hpp"
#include "runout/io/vtk_writer.hpp"

namespace runout::simulate {

namespace fs = std::filesystem;
using nlohmann::json;
using sph::Vec3;
using Clock = std::chrono::steady_clock;

namespace {

json progress_json(const Progress& progress, const std::string& fingerprint, int threads) {
  return {{"phase", progress.phase}, {"next_snapshot", progress.next_snapshot}, {"relaxation", progress.relaxation},
          {"energy", progress.energy}, {"audit", progress.audit}, {"rest_since", progress.rest_since}, {"fingerprint", fingerprint},
          {"threads", threads}};
}

/// Writes `path` through a temporary name so that it is either complete or absent: a failed
/// write (a full disk) leaves the earlier `path`, the last good checkpoint, as it was.
template <typename TWrite>
void write_atomically(const fs::path& path, TWrite&& write) {
  const fs::path partial = path.string() + ".partial";
  std::error_code code;
  try {
    write(partial);
  } catch (...) {
    fs::remove(partial, code);
    throw;
  }
  fs::rename(partial, path, code);
  if (code) throw Error("'" + path.string() + "': cannot finalise (" + code.message() + ")");
}

}  // namespace

json displacement_figures(const sph::Particles& p, const std::vector<Vec3>& start) {
  double largest = 0.0, sum = 0.0, largest_horizontal = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != sph::ParticleKind::soil) continue;
    const Vec3& x0 = start[p.id[i]];
    const double dx = p.position[i][0] - x0[0], dy = p.position[i][1] - x0[1], dz = p.position[i][2] - x0[2];
    const double length = std::sqrt(dx * dx + dy * dy + dz * dz);
    largest = std::max(largest, length);
    largest_horizontal = std::max(largest_horizontal, std::sqrt(dx * dx + dy * dy));
    sum += length;
    ++count;
  }
  return {{"max_m", largest}, {"mean_m", count > 0 ? sum / static_cast<double>(count) : 0.0}, {"max_horizontal_m", largest_horizontal}};
}

double gravity_work(const sph::Particles& p, const std::vector<Vec3>& start, const Vec3& gravity) {
  double work = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != sph::ParticleKind::soil) continue;
    const Vec3& x0 = start[p.id[i]];
    work += p.mass[i] * (gravity[0] * (p.position[i][0] - x0[0]) + gravity[1] * (p.position[i][1] - x0[1]) +
                         gravity[2] * (p.position[i][2] - x0[2]));
  }
  return work;
}

namespace {

constexpr double kAuditShareOfWork = 0.05, kAuditShareOfLargestRelease = 0.01;

double gravity_magnitude(const Scene& scene) {
  const Vec3& g = scene.settings.gravity;
  return std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
}

/// From the highest start to the bottom of the domain [m].
double scene_relief(const Scene& scene) {
  double top = -INFINITY;
  for (const auto& x0 : scene.start_position) top = std::max(top, x0[2]);
  return std::max(0.0, top - scene.domain.min[2]);
}

}  // namespace

double energy_audit_allowance(const Scene& scene) {
  double mass = 0.0;
  for (const double m : scene.input.mass) mass += m;
  return kAuditShareOfLargestRelease * mass * gravity_magnitude(scene) * scene_relief(scene);
}

void audit_sample(json& audit, double time, double kinetic, double work, double allowance) {
  const double excess = kinetic - (work + kAuditShareOfWork * std::abs(work) + allowance);
  audit["samples"] = audit.value("samples", 0) + 1;
  if (excess > audit.value("worst_excess_J", 0.0))
    audit.update({{"worst_excess_J", excess}, {"time_s", time}, {"kinetic_energy_J", kinetic}, {"gravity_work_J", work}});
}

json energy_audit(const json& audit, const json& energy, const Scene& scene, core::Log& log) {
  const double relief = scene_relief(scene), speed_bound = std::sqrt(2.0 * gravity_magnitude(scene) * relief);
  double peak_speed = 0.0, peak_speed_time = 0.0;
  for (const auto& sample : energy)
    if (sample[2].get<double>() > peak_speed) {
      peak_speed = sample[2].get<double>();
      peak_speed_time = sample[0].get<double>();
    }
  const bool energy_broken = audit.value("worst_excess_J", 0.0) > 0.0, speed_broken = peak_speed > speed_bound;
  char line[400];
  if (energy_broken) {
    const double kinetic = audit.at("kinetic_energy_J"), work = audit.at("gravity_work_J");
    std::snprintf(line, sizeof line,
                  "simulate: energy from nowhere: at t = %.4g s the kinetic energy was %.4g J where gravity had done %.4g J of work "
                  "(allowed: 1.05 times it plus %.3g J); check the terrain for steps and the materials' densities and stiffness",
                  audit.at("time_s").get<double>(), kinetic, work, energy_audit_allowance(scene));
    log.warning(line);
  }
  if (speed_broken) {
    std::snprintf(line, sizeof line,
                  "simulate: a particle reached %.4g m/s at t = %.4g s, faster than free fall over the scene's relief of %.4g m (%.4g m/s)",
                  peak_speed, peak_speed_time, relief, speed_bound);
    log.warning(line);
  }
  return {{"samples_checked", audit.value("samples", 0)},
          {"kinetic_exceeds_gravity_work", energy_broken},
          {"worst", energy_broken ? json{{"time_s", audit.at("time_s")}, {"kinetic_energy_J", audit.at("kinetic_energy_J")},
                                         {"gravity_work_J", audit.at("gravity_work_J")}}
                                  : json(nullptr)},
          {"allowed", "E_k <= 1.05 W_g + 0.01 m g H"},
          {"relief_m", relief},
          {"free_fall_speed_m_s", speed_bound},
          {"peak_speed_m_s", peak_speed},
          {"speed_exceeds_free_fall", speed_broken}};
}

std::vector<std::pair<std::string, std::vector<double>>> derived_fields(const sph::Particles& p,
                                                                        const std::vector<const material::ConstitutiveModel*>& models) {
  std::vector<std::pair<std::string, std::vector<double>>> fields;
  std::vector<std::vector<std::size_t>> slot(models.size());  // model -> field index of each of its names
  for (std::size_t k = 0; k < models.size(); ++k)
    for (const auto& name : models[k]->derived_field_names()) {
      auto found = std::find_if(fields.begin(), fields.end(), [&](const auto& f) { return f.first == name; });
      if (found == fields.end()) {
        fields.push_back({name, std::vector<double>(p.size(), 0.0)});
        found = fields.end() - 1;
      }
      slot[k].push_back(static_cast<std::size_t>(found - fields.begin()));
    }
  if (fields.empty()) return fields;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != sph::ParticleKind::soil || slot[p.material[i]].empty()) continue;
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    const std::vector<double> values = models[p.material[i]]->derived_fields(point, p.velocity_gradient[i]);
    for (std::size_t f = 0; f < values.size(); ++f) fields[slot[p.material[i]][f]].second[i] = values[f];
  }
  return fields;
}

SimulationRun::SimulationRun(const SceneSettings& settings, Scene& scene, const json& identity, int threads, core::Log& log, std::string where)
    : settings_(settings),
      scene_(scene),
      log_(log),
      where_(std::move(where)),
      work_(settings.output / kWorkFolder),
      checkpoint_path_(work_ / "checkpoint.h5"),
      fingerprint_(identity.dump()),
      threads_(threads > 0 ? threads : omp_get_max_threads()) {
  omp_set_num_threads(threads_);
  audit_allowance_ = energy_audit_allowance(scene_);
  // Snapshot times: every interval from 0, and the end time.
  const double end_time = settings.end_time, interval = settings.snapshot_interval;
  const auto intervals = static_cast<std::size_t>(std::floor(end_time / interval + 1e-9));
  for (std::size_t k = 0; k <= intervals; ++k) snapshot_times_.push_back(static_cast<double>(k) * interval);
  if (end_time - snapshot_times_.back() > 1e-9 * end_time) snapshot_times_.push_back(end_time);
}

std::string SimulationRun::snapshot_name(std::size_t k) {
  char name[48];
  std::snprintf(name, sizeof name, "snapshot_%04zu.vtu", k);
  return name;
}

void SimulationRun::open_work_folder(bool start_over) {
  std::error_code code;
  if (fs::exists(checkpoint_path_) && start_over)
    log_.info("simulate: discarding the interrupted run in " + work_.string() + " (this stage starts over)");
  if (fs::exists(checkpoint_path_) && !start_over && settings_.resume) {
    std::string metadata;
    sph::SolverState state = read_checkpoint(checkpoint_path_, &metadata);
    const json saved = json::parse(metadata, nullptr, false);
    // The identity is the configuration and the digests of the input files' content: a change
    // of configuration is the user's to decide on, a changed input file makes the checkpoint
    // another run's (a terrain.h5 lowered by 30 m at the same path had resumed).
    const json saved_identity = saved.is_discarded() ? json() : json::parse(saved.value("fingerprint", std::string()), nullptr, false);
    const json identity = json::parse(fingerprint_);
    const auto configuration_of = [](json id) {
      if (id.is_object()) {
        id.erase("inputs");
        id.erase("particles_file");  // the size and time of releases before the digests
      }
      return id;
    };
    if (saved_identity.is_discarded() || configuration_of(saved_identity) != configuration_of(identity))
      throw ConfigError(where_ + ": output '" + settings_.output.string() +
                        "' holds an interrupted run of another configuration; set resume = false to discard it");
    std::string changed;
    for (const auto& [name, digest] : identity.at("inputs").items())
      if (!saved_identity.contains("inputs") || saved_identity.at("inputs").value(name, json()) != digest)
        changed += (changed.empty() ? "" : ", ") + name;
    if (!changed.empty())
      log_.warning("simulate: the checkpoint in " + work_.string() + " was made from other input files (" + changed +
                   " changed since): starting over");
    else {
      progress_.phase = saved.at("phase").get<std::string>();
      progress_.next_snapshot = saved.at("next_snapshot").get<std::size_t>();
      progress_.relaxation = saved.at("relaxation");
      progress_.energy = saved.value("energy", json::array());
      progress_.audit = saved.value("audit", json::object());
      progress_.rest_since = saved.value("rest_since", -1.0);
      for (const json& sample : progress_.energy) peak_energy_ = std::max(peak_energy_, sample[1].get<double>());
      if (saved.at("threads").get<int>() != threads_)
        log_.warning("simulate: resuming with " + std::to_string(threads_) + " threads where the run had " +
                     std::to_string(saved.at("threads").get<int>()) + ": the continuation is valid but not bit-identical");
      resumed_from_ = (progress_.phase == "run" ? settings_.relaxation_time : 0.0) + state.status.time;
      last_checkpoint_time_ = state.status.time;
      resumed_state_ = std::move(state);
    }
  }
  if (!resumed_state_) {
    fs::remove_all(work_, code);
    if (!fs::create_directories(work_, code) && code)
      throw InputDataError("output '" + settings_.output.string() + "': cannot create " + work_.string() + " (" + code.message() + ")");
  }
  log_.attach_file((work_ / "simulate.log").string());
  std::ostringstream line;
  line << "simulate: " << scene_.input.size() << " particles, " << scene_.plane_wall_count + scene_.terrain_wall_count << " wall particles";
  if (scene_.terrain && settings_.terrain_walls_near_flow) line << " and the terrain's made near the flow";
  line << " (" << scene_.layers << " layers), dx " << scene_.dx << " m, h " << scene_.settings.smoothing_length << " m, " << threads_
       << " threads";
  log_.info(line.str());
  if (resumed_state_)
    log_.info("simulate: resuming the " + progress_.phase + " phase at t = " + core::format_figure(resumed_state_->status.time) + " s");
  last_checkpoint_ = Clock::now();
}

std::string SimulationRun::checkpoint_note() const {
  std::ostringstream note;
  if (last_checkpoint_time_ >= 0.0 && fs::exists(checkpoint_path_))
    note << "; the last checkpoint (t = " << last_checkpoint_time_ << " s) is kept in " << work_.string();
  else
    note << "; no checkpoint was written yet (one is written every checkpoint_interval_s = " << settings_.checkpoint_interval
         << " s of wall time)";
  return note.str();
}

template <typename TWrite>
void SimulationRun::with_checkpoint_note(TWrite&& write) const {
  try {
    write();
  } catch (const Error& error) {
    throw Error(std::string("simulate: ") + error.what() + checkpoint_note());
  }
}

void SimulationRun::write_checkpoint(const sph::Solver& solver) {
  with_checkpoint_note([&] {
    write_atomically(checkpoint_path_, [&](const fs::path& path) {
      simulate::write_checkpoint(path, solver.state(), version_line(), progress_json(progress_, fingerprint_, threads_).dump());
    });
  });
  last_checkpoint_ = Clock::now();
  last_checkpoint_time_ = solver.status().time;
}

void SimulationRun::check_step(const sph::Solver& solver, double remaining, const char* phase) const {
  const auto& status = solver.status();
  if (status.dt < 1e-3 * first_dt_ && !(remaining < 2.0 * status.dt)) {
    // A collapsed time step is a failure to report, not to grind through: name the limit
    // and the particle that set it, with its state.
    const auto& q = solver.particles();
    const auto limit = solver.last_time_step_limit();
    const std::size_t i = limit.particle;
    const auto magnitude = [](const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); };
    const auto& origin = scene_.input.origin;
    std::ostringstream message;
    message << "simulate: the time step collapsed in the " << phase << " phase at t = " << status.time << " s (dt " << status.dt
            << " s, first " << first_dt_ << " s), limited by " << limit.limit << " at particle " << q.id[i] << " at "
            << format_point({q.position[i][0] + origin[0], q.position[i][1] + origin[1], q.position[i][2] + origin[2]})
            << " (its state after the step: speed " << magnitude(q.velocity[i]) << " m/s, acceleration " << magnitude(q.acceleration[i])
            << " m/s^2, density " << q.density[i] << " kg/m^3, mean stress " << q.stress[i].trace() / 3.0 << " Pa)" << checkpoint_note();
    throw Error(message.str());
  }
  // A NaN or infinity in the soil the solver reports itself (NonFiniteState); what is left to
  // catch here is a step that did not advance or an energy that overflowed.
  if (!std::isfinite(status.kinetic_energy) || !(status.dt > 0)) {
    std::ostringstream message;
    message << "simulate: the solution diverged in the " << phase << " phase at step " << status.steps << " (t = " << status.time
            << " s, dt " << status.dt << " s); lower cfl or check the materials" << checkpoint_note();
    throw Error(message.str());
  }
}

void SimulationRun::advance(sph::Solver& solver, double target, double offset, const char* phase) {
  const auto began = Clock::now();
  const double end_time = settings_.end_time;
  while (!solver.reached(target)) {
    const double remaining = target - solver.status().time;
    try {
      solver.step_towards(target);
    } catch (const sph::NonFiniteState& failure) {
      // The solver is back at the last good step: keep it as the checkpoint, for a look at
      // the state that failed and to resume from once the cause is found.
      if (failure.rolled_back && solver.status().steps > 0) write_checkpoint(solver);
      std::ostringstream message;
      message << "simulate: the step from t = " << failure.step_start_s << " s in the " << phase << " phase left a non-finite "
              << failure.field << " in particle " << failure.particle_id << "; the run stopped there (lower cfl or check the materials)"
              << checkpoint_note();
      throw Error(message.str());
    }
    ++steps_;
    const auto& status = solver.status();
    if (first_dt_ == 0.0) first_dt_ = status.dt;
    // The kinetic-energy history E_k(t) of the run (docs/model.md's runout metrics).
    if (std::string_view(phase) == "run" &&
        (progress_.energy.empty() || status.time >= progress_.energy.back()[0].get<double>() + end_time / 1000.0)) {
      progress_.energy.push_back({status.time, status.kinetic_energy, status.max_speed});
      audit_sample(progress_.audit, status.time, status.kinetic_energy, gravity_work(solver.particles(), scene_.start_position, scene_.settings.gravity),
                   audit_allowance_);
    }
    check_step(solver, remaining, phase);
    if (std::string_view(phase) == "run" && settings_.rest.enabled && rest_held(status)) {
      ended_at_rest_ = status.time;
      break;
    }
    if (core::interrupt_signal() != 0) {
      // Asked to stop: keep this step as the checkpoint, so nothing run so far is lost.
      write_checkpoint(solver);
      core::throw_if_interrupted("simulate", checkpoint_note() + "; rerun the same command to resume from it");
    }
    char detail[160];
    std::snprintf(detail, sizeof detail, "%s t = %.4g s, step %llu, dt %.3g s, %.3g steps/s", phase, status.time,
                  static_cast<unsigned long long>(status.steps), status.dt,
                  static_cast<double>(steps_) / std::max(1e-9, stepping_seconds_ + std::chrono::duration<double>(Clock::now() - began).count()));
    reporter_->update(offset + status.time, detail);
    if (std::chrono::duration<double>(Clock::now() - last_checkpoint_).count() >= settings_.checkpoint_interval) write_checkpoint(solver);
  }
  stepping_seconds_ += std::chrono::duration<double>(Clock::now() - began).count();
}

bool SimulationRun::rest_held(const sph::SolverStatus& status) {
  peak_energy_ = std::max(peak_energy_, status.kinetic_energy);
  const bool quiet = peak_energy_ > 0.0 && status.kinetic_energy <= settings_.rest.energy_share * peak_energy_ &&
                     status.max_speed <= settings_.rest.speed;
  if (!quiet) {
    progress_.rest_since = -1.0;
    return false;
  }
  if (progress_.rest_since < 0.0) progress_.rest_since = status.time;
  return status.time - progress_.rest_since >= settings_.rest.hold;
}

std::unique_ptr<sph::Solver> SimulationRun::make_solver(const sph::Particles& particles,
                                                        const std::vector<const material::ConstitutiveModel*>& models,
                                                        const sph::SolverSettings& settings) const {
  std::optional<sph::TerrainContact> contact;
  if (scene_.terrain)
    contact.emplace(*scene_.terrain, settings_.friction, scene_.zones,
                    settings_.terrain_walls_near_flow ? scene_.terrain_wall_lattice : std::nullopt);
  auto solver = std::make_unique<sph::Solver>(particles, models, settings_.walls, settings, std::move(contact));
  solver->set_domain(scene_.domain);
  return solver;
}

void SimulationRun::relax() {
  const double relaxation_time = settings_.relaxation_time;
  sph::SolverSettings damped = scene_.settings;
  damped.damping = scene_.relaxation_damping;
  const std::unique_ptr<sph::Solver> relaxation = make_solver(scene_.particles, scene_.relaxation_models, damped);
  if (resumed_state_) relaxation->restore(std::move(*resumed_state_));
  resumed_state_.reset();
  advance(*relaxation, relaxation_time, 0.0, "relaxation");
  const auto& status = relaxation->status();
  progress_.relaxation = displacement_figures(relaxation->particles(), scene_.start_position);
  progress_.relaxation.update({{"time_s", relaxation_time}, {"damping_per_s", scene_.relaxation_damping}, {"steps", status.steps},
                               {"final_kinetic_energy_J", status.kinetic_energy}, {"final_max_speed_m_s", status.max_speed},
                               {"wall_corrections", status.wall_corrections}});
  log_.info("simulate: relaxation over " + core::format_figure(relaxation_time) + " s moved particles by up to " +
            core::format_figure(progress_.relaxation["max_m"].get<double>()) + " m (mean " +
            core::format_figure(progress_.relaxation["mean_m"].get<double>()) + " m)");
  released_ = relaxation->particles();
}

std::unique_ptr<sph::Solver> SimulationRun::run() {
  const double relaxation_time = settings_.relaxation_time, total_time = relaxation_time + settings_.end_time;
  reporter_.emplace(log_, "simulate", "s", total_time);
  released_ = scene_.particles;
  if (relaxation_time > 0.0 && progress_.phase == "relaxation") relax();
  if (progress_.phase == "relaxation") {
    for (std::size_t i = 0; i < released_.size(); ++i) released_.velocity[i] = released_.acceleration[i] = {0, 0, 0};
    progress_.phase = "run";
    progress_.next_snapshot = 0;
  }
  std::unique_ptr<sph::Solver> solver = make_solver(released_, scene_.models, scene_.settings);
  if (resumed_state_) solver->restore(std::move(*resumed_state_));
  resumed_state_.reset();
  while (progress_.next_snapshot < snapshot_times_.size()) {
    advance(*solver, snapshot_times_[progress_.next_snapshot], relaxation_time, "run");
    if (ended_at_rest_) {
      // The last snapshot is the state at rest; the later ones are not made.
      snapshot_times_.resize(progress_.next_snapshot + 1);
      snapshot_times_.back() = solver->status().time;
    }
    // No state with a NaN gets here: the solver stops at the step that makes one.
    with_checkpoint_note([&] {
      write_atomically(work_ / snapshot_name(progress_.next_snapshot), [&](const fs::path& path) {
        write_solver_particles_vtu(path, solver->particles(), scene_.input.origin, solver->status().time, scene_.start_position,
                                       false, derived_fields(solver->particles(), scene_.models), vtk_world());
      });
    });
    ++progress_.next_snapshot;
    if (ended_at_rest_) break;
  }
  if (ended_at_rest_)
    log_.info("simulate: the flow is at rest at t = " + core::format_figure(*ended_at_rest_) + " s (kinetic energy at most " +
              core::format_figure(100.0 * settings_.rest.energy_share) + "% of its peak and largest speed at most " +
              core::format_figure(settings_.rest.speed) + " m/s for " + core::format_figure(settings_.rest.hold) +
              " s): the run ends there (end_at_rest)");
  char detail[96];
  std::snprintf(detail, sizeof detail, "step %llu, %.3g steps/s", static_cast<unsigned long long>(solver->status().steps),
                static_cast<double>(steps_) / std::max(1e-9, stepping_seconds_));
  reporter_->finish(total_time, detail);
  return solver;
}

void SimulationRun::stage_from_work(core::OutputFolder& folder, const std::string& name) const {
  std::error_code code;
  const fs::path staged = folder.stage(name);
  fs::remove(staged, code);
  fs::create_hard_link(work_ / name, staged, code);
  if (code) fs::copy_file(work_ / name, staged, fs::copy_options::overwrite_existing, code);
  if (code) throw Error("simulate: cannot publish " + (work_ / name).string() + " (" + code.message() + ")");
}

}  // namespace runout::simulate
