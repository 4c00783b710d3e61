#include "runout/sph/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "runout/sph/kernels.hpp"
#include "solver_detail.hpp"

namespace runout::sph {

using material::Matrix3;

using detail::dot;
using detail::kChunk;

void StepScratch::permute(const std::vector<std::uint32_t>& order, std::size_t count) {
  if (sound_speed.size() == count) {
    std::vector<double> reordered(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) reordered[i] = sound_speed[order[i]];
    sound_speed.swap(reordered);
  } else {
    sound_speed.clear();
  }
  // Made afresh by their passes before any read: emptied, their memory kept, rather than
  // gathered into the new order for nothing.
  volume.clear();
  density_weight.clear();
  gradient_correction.clear();
  artificial_stress.clear();
}

Solver::Solver(Particles particles, std::vector<const material::ConstitutiveModel*> models, std::vector<PlaneWall> walls,
               SolverSettings settings, std::optional<TerrainContact> terrain)
    : particles_(std::move(particles)), models_(std::move(models)), walls_(std::move(walls)), settings_(settings), terrain_(std::move(terrain)) {
  if (!(settings_.smoothing_length > 0)) throw std::invalid_argument("sph solver: smoothing length must be positive");
  if (terrain_ && !(settings_.particle_spacing > 0)) throw std::invalid_argument("sph solver: terrain contact needs the particle spacing");
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (particles_.kind[i] == ParticleKind::soil && (particles_.material[i] >= models_.size() || models_[particles_.material[i]] == nullptr))
      throw std::invalid_argument("sph solver: particle " + std::to_string(i) + " has no constitutive model");
  for (const auto& wall : walls_)
    if (std::abs(dot(wall.normal, wall.normal) - 1.0) > 1e-9) throw std::invalid_argument("sph solver: wall normal must be a unit vector");
  if (!(settings_.density_floor_ratio > 0 && settings_.density_floor_ratio <= 1 && settings_.density_ceiling_ratio >= 1))
    throw std::invalid_argument("sph solver: density bounds must bracket the reference density");
  density_floor_.assign(models_.size(), 0.0);
  for (std::size_t k = 0; k < models_.size(); ++k) {
    double ratio = settings_.density_floor_ratio;
    if (k < settings_.material_density_floor_ratio.size() && !std::isnan(settings_.material_density_floor_ratio[k]))
      ratio = settings_.material_density_floor_ratio[k];
    if (!(ratio > 0 && ratio <= 1)) throw std::invalid_argument("sph solver: a material's density floor must be in (0, 1]");
    if (models_[k] != nullptr) density_floor_[k] = ratio * models_[k]->reference_density();
  }
  scratch_.sound_speed.assign(particles_.size(), 0.0);
  if (settings_.artificial_stress > 0 && !(settings_.particle_spacing > 0))
    throw std::invalid_argument("sph solver: the artificial stress needs the particle spacing");
}

std::vector<std::size_t> Solver::particles_at_density_floor() const {
  const auto& p = particles_;
  std::vector<std::size_t> count(density_floor_.size(), 0);
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == ParticleKind::soil && p.density[i] <= density_floor_[p.material[i]]) ++count[p.material[i]];
  return count;
}

void Solver::update_neighbours(bool force) {
  const double h = settings_.smoothing_length;
  const double radius = (2.0 + settings_.neighbour_skin) * h;
  // The wall flags of the last build still hold: walls are made and dropped only at builds.
  if (!force && lists_still_complete(particles_.position, positions_at_build_, wall_flags_, settings_.neighbour_skin * h)) return;
  if (terrain_ && terrain_->makes_walls()) remake_terrain_walls(radius);
  // Reorder by cell for memory locality, then list neighbours on the reordered arrays.
  cells_.build(particles_.position, radius);
  const std::vector<std::uint32_t> order = cells_.cell_order();
  scratch_.permute(order, particles_.size());
  particles_.permute(order);
  cells_.build(particles_.position, radius);
  cells_.neighbour_lists(particles_.position, radius, neighbours_, &wall_flags());
  find_active_walls();
  positions_at_build_ = particles_.position;
  ++status_.neighbour_rebuilds;
}

void Solver::remake_terrain_walls(double radius) {
  std::vector<std::uint32_t> kept;
  const std::size_t count_before = particles_.size();
  const std::uint64_t added = terrain_->remake_walls(particles_, radius, kept);
  if (!kept.empty()) scratch_.permute(kept, count_before);
  scratch_.sound_speed.resize(particles_.size(), 0.0);
  status_.terrain_wall_particles = added;
  status_.peak_terrain_wall_particles = std::max(status_.peak_terrain_wall_particles, added);
}

const std::vector<std::uint8_t>& Solver::wall_flags() {
  // Wall particles need only their soil neighbours (the extrapolation reads nothing else).
  wall_flags_.resize(particles_.size());
  for (std::size_t i = 0; i < particles_.size(); ++i) wall_flags_[i] = particles_.kind[i] == ParticleKind::wall ? 1 : 0;
  return wall_flags_;
}

void Solver::find_active_walls() {
  auto& p = particles_;
  active_walls_.clear();
  if (terrain_) wall_normals_.assign(p.size(), Vec3{0, 0, 1});
  for (std::size_t w = 0; w < p.size(); ++w) {
    if (p.kind[w] != ParticleKind::wall) continue;
    bool reached = false;
    for (std::uint32_t k = neighbours_.start[w]; k < neighbours_.start[w + 1] && !reached; ++k)
      reached = p.kind[neighbours_.neighbours[k]] == ParticleKind::soil;
    if (reached) {
      active_walls_.push_back(static_cast<std::uint32_t>(w));
      // Wall particles do not move: the terrain's normal over one is looked up once per list
      // build, not per pair (the lookups were over a quarter of the walls' time on terrain).
      TerrainSurface::Sample surface;
      if (p.wall[w] == kTerrainWall && terrain_ && terrain_->surface().sample(p.position[w][0], p.position[w][1], surface))
        wall_normals_[w] = surface.normal;
    } else {
      // What extrapolate_walls would give it: no soil within the kernel's support.
      p.stress[w] = Matrix3::Zero();
      p.velocity[w] = {0, 0, 0};
    }
  }
}

SolverState Solver::state() const {
  SolverState copy;
  copy_state(copy);
  return copy;
}

void Solver::copy_state(SolverState& out) const {
  out.particles = particles_;
  out.status = status_;
  out.positions_at_build = positions_at_build_;
  out.basal_push = terrain_ ? terrain_->smoothed_push() : std::vector<double>();
  out.basal_push.resize(particles_.size(), 0.0);  // empty before the first step or without terrain
  out.started = started_;
}

NonFiniteState::NonFiniteState(std::uint32_t particle_id_, std::string field_, double step_start_s_, bool rolled_back_)
    : std::runtime_error("sph solver: the step from t = " + std::to_string(step_start_s_) + " s left a non-finite " + field_ +
                         " in particle " + std::to_string(particle_id_)),
      particle_id(particle_id_),
      field(std::move(field_)),
      step_start_s(step_start_s_),
      rolled_back(rolled_back_) {}

namespace {

/// Where a step left a non-finite value: the field that a step computes first among those
/// holding one (drift, continuity, the constitutive update, then the kick, so the field
/// named is the origin, not the neighbours' velocities it spread to), and the first soil
/// particle (by index) holding it there.
std::optional<std::pair<std::size_t, const char*>> first_non_finite_soil(const Particles& p) {
  const auto count = static_cast<std::ptrdiff_t>(p.size());
  const auto finite3 = [](const Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); };
  const auto first_where = [&](auto&& finite) {
    std::ptrdiff_t first = count;
#pragma omp parallel for schedule(static) reduction(min : first)
    for (std::ptrdiff_t i = 0; i < count; ++i)
      if (p.kind[i] == ParticleKind::soil && i < first && !finite(static_cast<std::size_t>(i))) first = i;
    return first;
  };
  // One pass over every field first: it is all a healthy step costs.
  if (first_where([&](std::size_t i) {
        return finite3(p.position[i]) && std::isfinite(p.density[i]) && std::isfinite(p.pore_pressure[i]) && p.stress[i].allFinite() &&
               finite3(p.velocity[i]);
      }) == count)
    return std::nullopt;
  const std::pair<const char*, std::function<bool(std::size_t)>> fields[] = {
      {"position", [&](std::size_t i) { return finite3(p.position[i]); }},
      {"density", [&](std::size_t i) { return std::isfinite(p.density[i]); }},
      {"stress", [&](std::size_t i) { return p.stress[i].allFinite(); }},
      {"pore_pressure", [&](std::size_t i) { return std::isfinite(p.pore_pressure[i]); }},
      {"velocity", [&](std::size_t i) { return finite3(p.velocity[i]); }}};
  for (const auto& [name, finite] : fields)
    if (const std::ptrdiff_t first = first_where(finite); first < count) return std::make_pair(static_cast<std::size_t>(first), name);
  return std::nullopt;
}

}  // namespace

void Solver::restore(SolverState state) {
  if (state.positions_at_build.size() != state.particles.size() || state.basal_push.size() != state.particles.size())
    throw std::invalid_argument("sph solver: checkpoint arrays do not fit together");

  particles_ = std::move(state.particles);
  status_ = state.status;
  positions_at_build_ = std::move(state.positions_at_build);
  started_ = state.started;
  if (terrain_) terrain_->restore_smoothed_push(std::move(state.basal_push));
  scratch_.sound_speed.assign(particles_.size(), 0.0);
  refresh_sound_speeds();
  // The lists of the interrupted run were built from positions_at_build on the same order.
  const double radius = (2.0 + settings_.neighbour_skin) * settings_.smoothing_length;
  cells_.build(positions_at_build_, radius);
  cells_.neighbour_lists(positions_at_build_, radius, neighbours_, &wall_flags());
  find_active_walls();
}

void Solver::refresh_sound_speeds() {
  const auto& p = particles_;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    scratch_.sound_speed[i] = models_[p.material[i]]->wave_speed(point);
  }
}

void Solver::constitutive_update(double dt) {
  const auto count = static_cast<std::ptrdiff_t>(particles_.size());
  auto& p = particles_;
#pragma omp parallel for schedule(dynamic, kChunk)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const material::ConstitutiveModel& model = *models_[p.material[i]];
    material::MaterialPoint point;
    point.stress = p.stress[i];
    point.density = p.density[i];
    point.pore_pressure = p.pore_pressure[i];
    model.update(point, p.velocity_gradient[i], dt);
    p.stress[i] = point.stress;
    p.pore_pressure[i] = point.pore_pressure;
    scratch_.sound_speed[i] = model.wave_speed(point);
  }
}

void Solver::enforce_walls() {
  auto& p = particles_;
  std::uint64_t corrections = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    for (const auto& wall : walls_) {
      const Vec3 offset = {p.position[i][0] - wall.point[0], p.position[i][1] - wall.point[1], p.position[i][2] - wall.point[2]};
      const double distance = dot(offset, wall.normal);
      if (distance >= 0.0) continue;
      for (int d = 0; d < 3; ++d) p.position[i][d] -= distance * wall.normal[d];
      const double normal_speed = dot(p.velocity[i], wall.normal);
      if (normal_speed < 0.0)
        for (int d = 0; d < 3; ++d) p.velocity[i][d] -= normal_speed * wall.normal[d];
      ++corrections;
    }
  }
  status_.wall_corrections += corrections;
}

void Solver::enforce_terrain() {
  if (!terrain_) return;
  const double depth_unit = settings_.particle_spacing > 0.0 ? settings_.particle_spacing : settings_.smoothing_length;  // [m]
  const TerrainGuardCounts counts = terrain_->enforce(particles_, depth_unit);
  status_.terrain_corrections += counts.corrections;
  for (std::size_t bin = 0; bin < 5; ++bin) status_.terrain_correction_depths[bin] += counts.depths[bin];
  status_.terrain_violations += counts.violations;
  status_.off_terrain += counts.outside;
  status_.departed += counts.outside;  // each left the run (TerrainContact::enforce)
}

double Solver::stable_dt() const { return time_step_limit().dt; }

Solver::TimeStepLimit Solver::time_step_limit() const {
  const auto& p = particles_;
  const double h = settings_.smoothing_length;
  TimeStepLimit result;
  result.dt = settings_.max_dt;
  const auto consider = [&](double dt, const char* limit, std::size_t i) {
    if (dt < result.dt) result = {limit, i, dt};
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const double signal = scratch_.sound_speed[i] + std::sqrt(dot(p.velocity[i], p.velocity[i]));
    if (signal > 0) consider(settings_.cfl * h / signal, "sound and flow speed", i);
    const double acceleration = std::sqrt(dot(p.acceleration[i], p.acceleration[i]));
    if (acceleration > 0) consider(settings_.force_factor * std::sqrt(h / acceleration), "acceleration", i);
    if (settings_.viscosity > 0) consider(settings_.viscous_factor * h * h * p.density[i] / settings_.viscosity, "viscosity", i);
  }
  return result;
}

void Solver::update_status() {
  const auto& p = particles_;
  double energy = 0.0, speed = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const double v2 = dot(p.velocity[i], p.velocity[i]);
    energy += 0.5 * p.mass[i] * v2;
    speed = std::max(speed, std::sqrt(v2));
  }
  status_.kinetic_energy = energy;
  status_.max_speed = speed;
  std::size_t soil = 0, listed = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == ParticleKind::soil) {
      ++soil;
      listed += neighbours_.start[i + 1] - neighbours_.start[i];
    }
  status_.mean_neighbours = soil > 0 ? static_cast<double>(listed) / static_cast<double>(soil) : 0.0;
}

namespace {
template <typename TFunction>
void with_kernel(KernelType kernel, TFunction&& function) {
  if (kernel == KernelType::wendland_c2) function(WendlandC2<3>{});
  else function(CubicSpline<3>{});
}
}  // namespace

double Solver::step() {
  const unsigned interval = settings_.last_good_state_interval;
  if (interval > 0 && status_.steps % interval == 0) copy_state(last_good_);
  const double step_start = status_.time;
  const double dt = advance_one_step();
  if (const auto bad = first_non_finite_soil(particles_)) {
    const auto id = particles_.id[bad->first];
    if (interval > 0) {
      if (last_good_.started) {
        restore(std::move(last_good_));
      } else {
        // The first step failed: back to the initial particles, started again from scratch.
        particles_ = std::move(last_good_.particles);
        status_ = last_good_.status;
        started_ = false;
      }
    }
    throw NonFiniteState(id, bad->second, step_start, interval > 0);
  }
  return dt;
}

/// Wall-clock time of the step's phases: lap(bucket) adds the time since the last lap.
class Solver::PhaseClock {
 public:
  explicit PhaseClock(SolverTimings& timings) : timings_(timings), mark_(std::chrono::steady_clock::now()) {}
  void lap(double SolverTimings::*bucket) {
    const auto now = std::chrono::steady_clock::now();
    timings_.*bucket += std::chrono::duration<double>(now - mark_).count();
    mark_ = now;
  }

 private:
  SolverTimings& timings_;
  std::chrono::steady_clock::time_point mark_;
};


void Solver::kick(double dt) {
  auto& p = particles_;
  const auto count = static_cast<std::ptrdiff_t>(p.size());  // the list build may remake the terrain walls
  // The element-wise updates in parallel too (serial they were 4% of a 5 m Shenzhen step).
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i)
    if (p.kind[i] == ParticleKind::soil)
      for (int d = 0; d < 3; ++d) p.velocity[i][d] += dt * p.acceleration[i][d];
}

void Solver::drift(double dt) {
  auto& p = particles_;
  const auto count = static_cast<std::ptrdiff_t>(p.size());
#pragma omp parallel for schedule(static)
  for (std::ptrdiff_t i = 0; i < count; ++i)
    if (p.kind[i] == ParticleKind::soil)
      for (int d = 0; d < 3; ++d) p.position[i][d] += dt * p.velocity[i][d];
}

void Solver::freeze_departed() {
  if (!has_domain_) return;
  auto& p = particles_;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const auto& x = p.position[i];
    bool inside = true;
    for (int d = 0; d < 3; ++d) inside = inside && x[d] >= domain_.min[d] && x[d] <= domain_.max[d];
    if (inside) continue;
    p.leave_run(i);
    ++status_.departed;
  }
}

void Solver::advance_density(double dt) {
  auto& p = particles_;
  std::uint64_t limited = 0;
  const auto count = static_cast<std::ptrdiff_t>(p.size());  // the list build may have remade the terrain walls
#pragma omp parallel for schedule(static) reduction(+ : limited)
  for (std::ptrdiff_t i = 0; i < count; ++i) {
    if (p.kind[i] != ParticleKind::soil) continue;
    const double reference = models_[p.material[i]]->reference_density();
    const double updated = p.density[i] + dt * p.density_rate[i];
    p.density[i] = std::clamp(updated, density_floor_[p.material[i]], settings_.density_ceiling_ratio * reference);
    if (p.density[i] != updated) ++limited;
  }
  status_.density_limited += limited;
}

void Solver::apply_basal_friction(double dt) {
  if (terrain_) terrain_->apply_friction(particles_, dt);
}

template <typename TKernel>
void Solver::smooth_terrain_push() {
  if (terrain_) terrain_->smooth_push<TKernel>(particles_, neighbours_, scratch_.volume, scratch_.pair_factor, settings_.smoothing_length);
}

template <typename TKernel>
void Solver::evaluate_initial_state(PhaseClock& clock) {
  update_neighbours(true);
  clock.lap(&SolverTimings::neighbour_search);
  constitutive_update(0.0);  // sound speeds of the initial state
  extrapolate_walls<TKernel>();
  rates_of_deformation<TKernel>();  // also caches the pairs' kernel gradients for the momentum pass
  accelerations<TKernel>();
  smooth_terrain_push<TKernel>();
  started_ = true;
}

double Solver::advance_one_step() {
  PhaseClock clock(status_.timings);
  if (!started_) with_kernel(settings_.kernel, [&](auto kernel) { evaluate_initial_state<decltype(kernel)>(clock); });
  clock.lap(&SolverTimings::integration);
  last_limit_ = time_step_limit();
  const double dt = last_limit_.dt;
  status_.dt = dt;
  kick(0.5 * dt);
  clock.lap(&SolverTimings::integration);
  apply_basal_friction(0.5 * dt);
  clock.lap(&SolverTimings::contact);
  drift(dt);
  enforce_walls();
  clock.lap(&SolverTimings::integration);
  enforce_terrain();
  clock.lap(&SolverTimings::contact);
  freeze_departed();
  clock.lap(&SolverTimings::integration);
  update_neighbours(false);
  clock.lap(&SolverTimings::neighbour_search);
  with_kernel(settings_.kernel, [&](auto kernel) {
    using Kernel = decltype(kernel);
    // Wall velocities from the half-step velocities first: the soil's velocity gradient next
    // to a wall must see the wall's current mirror, not last step's (a lag that drives an
    // instability in elastic solids).
    extrapolate_walls<Kernel>();
    clock.lap(&SolverTimings::walls);
    rates_of_deformation<Kernel>();
    clock.lap(&SolverTimings::deformation);
    advance_density(dt);
    constitutive_update(dt);
    clock.lap(&SolverTimings::constitutive);
    extrapolate_walls<Kernel>();
    clock.lap(&SolverTimings::walls);
    accelerations<Kernel>();
    clock.lap(&SolverTimings::momentum);
    smooth_terrain_push<Kernel>();
    clock.lap(&SolverTimings::contact);
  });
  kick(0.5 * dt);
  clock.lap(&SolverTimings::integration);
  apply_basal_friction(0.5 * dt);
  clock.lap(&SolverTimings::contact);
  status_.time += dt;
  ++status_.steps;
  update_status();
  clock.lap(&SolverTimings::integration);
  return dt;
}

double Solver::step_towards(double time) {
  const double remaining = time - status_.time;
  const double previous = settings_.max_dt;
  if (stable_dt() > remaining) settings_.max_dt = remaining;
  try {
    const double dt = step();
    settings_.max_dt = previous;
    return dt;
  } catch (...) {
    settings_.max_dt = previous;
    throw;
  }
}

void Solver::advance_to(double time) {
  while (!reached(time)) step_towards(time);
}

}  // namespace runout::sph
