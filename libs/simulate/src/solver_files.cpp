#include "runout/simulate/solver_files.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "runout/core/error.hpp"
#include "runout/io/array_file.hpp"
#include "runout/io/vtk_writer.hpp"

namespace runout::simulate {

namespace fs = std::filesystem;

namespace {

constexpr const char* kCheckpointFormat = "runout-checkpoint";

/// The doubles of `values` (Vec3: 3, Matrix3: 9 -- plain contiguous doubles, Eigen's
/// column-major) written as rows of `columns`.
template <typename T>
void put_reals(io::ArrayFileWriter& file, const char* name, const std::vector<T>& values, std::size_t columns) {
  static_assert(sizeof(T) == sizeof(double) * (sizeof(T) / sizeof(double)));
  file.array(name, reinterpret_cast<const double*>(values.data()), values.size(), columns);
}

/// Reads rows of `columns` doubles into `values`; returns the rows.
template <typename T>
std::size_t get_reals(const io::ArrayFileReader& file, const char* name, std::vector<T>& values, std::size_t columns) {
  const std::vector<double> flat = file.reals(name, columns);
  values.resize(flat.size() / columns);
  std::memcpy(static_cast<void*>(values.data()), flat.data(), flat.size() * sizeof(double));
  return values.size();
}

}  // namespace

void write_checkpoint(const fs::path& path, const sph::SolverState& state, const std::string& created_by, const std::string& metadata) {
  io::ArrayFileWriter file(path, kCheckpointFormat, kCheckpointFormatVersion, created_by, "checkpoint");
  file.text_attribute("metadata", metadata);
  const auto& s = state.status;
  file.attribute("status_reals", std::vector<double>{s.time, s.dt, s.kinetic_energy, s.max_speed, s.mean_neighbours, state.started ? 1.0 : 0.0});
  file.attribute("status_counts", std::vector<unsigned long long>{s.steps, s.neighbour_rebuilds, s.wall_corrections, s.terrain_corrections,
                                                                  s.terrain_violations, s.off_terrain, s.departed, s.density_limited,
                                                                  s.terrain_wall_particles, s.peak_terrain_wall_particles});
  file.attribute("terrain_correction_depths",
                 std::vector<unsigned long long>(s.terrain_correction_depths.begin(), s.terrain_correction_depths.end()));
  const auto& p = state.particles;
  put_reals(file, "position", p.position, 3);
  put_reals(file, "velocity", p.velocity, 3);
  put_reals(file, "acceleration", p.acceleration, 3);
  put_reals(file, "mass", p.mass, 1);
  put_reals(file, "density", p.density, 1);
  put_reals(file, "density_rate", p.density_rate, 1);
  put_reals(file, "stress", p.stress, 9);
  put_reals(file, "pore_pressure", p.pore_pressure, 1);
  put_reals(file, "velocity_gradient", p.velocity_gradient, 9);
  file.array("material", p.material.data(), p.material.size());
  static_assert(sizeof(sph::ParticleKind) == sizeof(std::uint8_t));
  file.array("kind", reinterpret_cast<const std::uint8_t*>(p.kind.data()), p.kind.size());
  file.array("wall", p.wall.data(), p.wall.size());
  file.array("id", p.id.data(), p.id.size());
  put_reals(file, "positions_at_build", state.positions_at_build, 3);
  put_reals(file, "basal_push", state.basal_push, 1);
  file.finish();
}

sph::SolverState read_checkpoint(const fs::path& path, std::string* metadata) {
  const io::ArrayFileReader file(path, kCheckpointFormat, kCheckpointFormatVersion, "checkpoint");
  if (metadata != nullptr) *metadata = file.text_attribute("metadata");
  sph::SolverState state;
  const auto reals = file.real_attribute("status_reals", 6);
  const auto counts = file.count_attribute("status_counts", 10);
  auto& s = state.status;
  s.time = reals[0];
  s.dt = reals[1];
  s.kinetic_energy = reals[2];
  s.max_speed = reals[3];
  s.mean_neighbours = reals[4];
  state.started = reals[5] != 0.0;
  s.steps = counts[0];
  s.neighbour_rebuilds = counts[1];
  s.wall_corrections = counts[2];
  s.terrain_corrections = counts[3];
  s.terrain_violations = counts[4];
  s.off_terrain = counts[5];
  s.departed = counts[6];
  s.density_limited = counts[7];
  s.terrain_wall_particles = counts[8];
  s.peak_terrain_wall_particles = counts[9];
  // A checkpoint written before the guard's depths were counted holds none; the counts start there.
  if (file.has_attribute("terrain_correction_depths")) {
    const auto depths = file.count_attribute("terrain_correction_depths", s.terrain_correction_depths.size());
    std::copy(depths.begin(), depths.end(), s.terrain_correction_depths.begin());
  }
  auto& p = state.particles;
  const std::size_t n = get_reals(file, "position", p.position, 3);
  p.material = file.uint16s("material");
  const std::vector<std::uint8_t> kinds = file.uint8s("kind");
  p.kind.resize(kinds.size());
  std::transform(kinds.begin(), kinds.end(), p.kind.begin(), [](std::uint8_t k) { return static_cast<sph::ParticleKind>(k); });
  p.wall = file.uint32s("wall");
  p.id = file.uint32s("id");
  const bool lengths_agree = get_reals(file, "velocity", p.velocity, 3) == n && get_reals(file, "acceleration", p.acceleration, 3) == n &&
                             get_reals(file, "mass", p.mass, 1) == n && get_reals(file, "density", p.density, 1) == n &&
                             get_reals(file, "density_rate", p.density_rate, 1) == n && get_reals(file, "stress", p.stress, 9) == n &&
                             get_reals(file, "pore_pressure", p.pore_pressure, 1) == n &&
                             get_reals(file, "velocity_gradient", p.velocity_gradient, 9) == n && p.material.size() == n &&
                             p.kind.size() == n && p.wall.size() == n && p.id.size() == n &&
                             get_reals(file, "positions_at_build", state.positions_at_build, 3) == n &&
                             get_reals(file, "basal_push", state.basal_push, 1) == n;
  if (!lengths_agree) throw InputDataError(file.where() + ": arrays of different lengths");
  return state;
}

void write_solver_particles_vtu(const fs::path& path, const sph::Particles& particles, const std::array<double, 3>& origin, double time_s,
                                const std::vector<sph::Vec3>& start_position, bool walls,
                                const std::vector<std::pair<std::string, std::vector<double>>>& extra, bool world_frame) {
  const sph::ParticleKind wanted = walls ? sph::ParticleKind::wall : sph::ParticleKind::soil;
  std::vector<std::size_t> chosen;
  for (std::size_t i = 0; i < particles.size(); ++i)
    if (particles.kind[i] == wanted) chosen.push_back(i);
  const std::size_t count = chosen.size();
  io::PointCloud cloud;
  cloud.origin = origin;
  cloud.frame = world_frame ? io::VtkFrame::world : io::VtkFrame::local;
  cloud.time_s = time_s;
  cloud.position.resize(count);
  std::vector<double> velocity(3 * count), speed(count), displacement(3 * count), acceleration(3 * count), mass(count), volume(count),
      density(count), pressure(count), pore_pressure(count), stress(6 * count), strain_rate(6 * count);
  std::vector<int> material(count), id(count);
  const bool with_displacement = !start_position.empty();
  for (std::size_t n = 0; n < count; ++n) {
    const std::size_t i = chosen[n];
    const auto& x = particles.position[i];
    const auto& v = particles.velocity[i];
    const auto& sigma = particles.stress[i];
    cloud.position[n] = x;
    for (int d = 0; d < 3; ++d) velocity[3 * n + d] = v[d];
    speed[n] = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (with_displacement) {
      const auto& x0 = start_position.at(particles.id[i]);
      for (int d = 0; d < 3; ++d) displacement[3 * n + d] = x[d] - x0[d];
    }
    for (int d = 0; d < 3; ++d) acceleration[3 * n + d] = particles.acceleration[i][d];
    mass[n] = particles.mass[i];
    density[n] = particles.density[i];
    volume[n] = particles.mass[i] / particles.density[i];
    const material::Matrix3& L = particles.velocity_gradient[i];
    const double rate[6] = {L(0, 0), L(1, 1), L(2, 2), 0.5 * (L(0, 1) + L(1, 0)), 0.5 * (L(1, 2) + L(2, 1)), 0.5 * (L(2, 0) + L(0, 2))};
    std::copy(rate, rate + 6, strain_rate.begin() + static_cast<std::ptrdiff_t>(6 * n));
    pressure[n] = -sigma.trace() / 3.0;
    pore_pressure[n] = particles.pore_pressure[i];
    const double voigt[6] = {sigma(0, 0), sigma(1, 1), sigma(2, 2), sigma(0, 1), sigma(1, 2), sigma(2, 0)};
    std::copy(voigt, voigt + 6, stress.begin() + static_cast<std::ptrdiff_t>(6 * n));
    material[n] = particles.material[i];
    id[n] = static_cast<int>(particles.id[i]);
  }
  auto& reals = cloud.reals;
  reals.push_back({"velocity_m_s", 3, std::move(velocity)});
  reals.push_back({"speed_m_s", 1, std::move(speed)});
  reals.push_back({"acceleration_m_s2", 3, std::move(acceleration)});
  if (with_displacement) reals.push_back({"displacement_m", 3, std::move(displacement)});
  reals.push_back({"mass_kg", 1, std::move(mass)});
  reals.push_back({"volume_m3", 1, std::move(volume)});
  reals.push_back({"density_kg_m3", 1, std::move(density)});
  reals.push_back({"pressure_Pa", 1, std::move(pressure)});
  reals.push_back({"stress_Pa", 6, std::move(stress)});
  reals.push_back({"strain_rate_1_s", 6, std::move(strain_rate)});
  reals.push_back({"pore_pressure_Pa", 1, std::move(pore_pressure)});
  for (const auto& [name, all] : extra) {
    if (all.size() != particles.size()) throw Error("vtu '" + path.string() + "': field " + name + " has the wrong length");
    std::vector<double> values(count);
    for (std::size_t n = 0; n < count; ++n) values[n] = all[chosen[n]];
    reals.push_back({name, 1, std::move(values)});
  }
  cloud.integers = {{"material", std::move(material)}, {"id", std::move(id)}};
  io::write_point_cloud_vtu(path, cloud);
}

}  // namespace runout::simulate
