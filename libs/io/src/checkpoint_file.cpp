#include "runout/io/checkpoint_file.hpp"

#include <algorithm>
#include <cstring>
#include <type_traits>

#include "hdf5_support.hpp"

namespace runout::io {

namespace fs = std::filesystem;
using namespace hdf5;

namespace {

/// Columns (doubles or integers per row) of each array, written as [rows, columns] datasets.
template <typename T>
void put(hid_t file, const char* name, hid_t type, const std::vector<T>& values, hsize_t columns, const std::string& where) {
  if (columns == 1) write_dataset(file, name, type, {values.size()}, values.data(), where);
  else write_dataset(file, name, type, {values.size(), columns}, values.data(), where);
}

template <typename T>
std::size_t get(hid_t file, const char* name, hid_t type, std::vector<T>& values, std::size_t columns, const std::string& where) {
  if constexpr (sizeof(T) % sizeof(double) == 0 && !std::is_integral_v<T> && !std::is_enum_v<T>) {
    std::vector<double> flat;
    const std::size_t rows = read_dataset(file, name, type, columns == 1 ? 0 : columns, flat, where);
    values.resize(rows);
    // Vec3 and Eigen::Matrix3d are plain contiguous doubles (3 and 9, column-major).
    std::memcpy(static_cast<void*>(values.data()), flat.data(), flat.size() * sizeof(double));
    return rows;
  } else {
    return read_dataset(file, name, type, 0, values, where);
  }
}

}  // namespace

void write_checkpoint_hdf5(const fs::path& path, const sph::SolverState& state, const std::string& created_by,
                           const std::string& metadata) {
  const std::string where = "checkpoint '" + path.string() + "'";
  Handle file(create_file(path, where), H5Fclose);
  write_header(file.get(), "runout-checkpoint", kCheckpointFormatVersion, created_by, where);
  write_string_attribute(file.get(), "metadata", metadata, where);
  const auto& s = state.status;
  const double reals[6] = {s.time, s.dt, s.kinetic_energy, s.max_speed, s.mean_neighbours, state.started ? 1.0 : 0.0};
  const unsigned long long counts[10] = {s.steps,         s.neighbour_rebuilds, s.wall_corrections, s.terrain_corrections,
                                         s.terrain_violations, s.off_terrain,     s.departed,         s.density_limited,
                                         s.terrain_wall_particles, s.peak_terrain_wall_particles};
  write_numeric_attribute(file.get(), "status_reals", H5T_NATIVE_DOUBLE, 6, reals, where);
  write_numeric_attribute(file.get(), "status_counts", H5T_NATIVE_ULLONG, 10, counts, where);
  write_numeric_attribute(file.get(), "terrain_correction_depths", H5T_NATIVE_ULLONG, s.terrain_correction_depths.size(),
                          s.terrain_correction_depths.data(), where);
  const auto& p = state.particles;
  put(file.get(), "position", H5T_NATIVE_DOUBLE, p.position, 3, where);
  put(file.get(), "velocity", H5T_NATIVE_DOUBLE, p.velocity, 3, where);
  put(file.get(), "acceleration", H5T_NATIVE_DOUBLE, p.acceleration, 3, where);
  put(file.get(), "mass", H5T_NATIVE_DOUBLE, p.mass, 1, where);
  put(file.get(), "density", H5T_NATIVE_DOUBLE, p.density, 1, where);
  put(file.get(), "density_rate", H5T_NATIVE_DOUBLE, p.density_rate, 1, where);
  put(file.get(), "stress", H5T_NATIVE_DOUBLE, p.stress, 9, where);
  put(file.get(), "pore_pressure", H5T_NATIVE_DOUBLE, p.pore_pressure, 1, where);
  put(file.get(), "velocity_gradient", H5T_NATIVE_DOUBLE, p.velocity_gradient, 9, where);
  put(file.get(), "material", H5T_NATIVE_UINT16, p.material, 1, where);
  put(file.get(), "kind", H5T_NATIVE_UINT8, p.kind, 1, where);
  put(file.get(), "wall", H5T_NATIVE_UINT32, p.wall, 1, where);
  put(file.get(), "id", H5T_NATIVE_UINT32, p.id, 1, where);
  put(file.get(), "positions_at_build", H5T_NATIVE_DOUBLE, state.positions_at_build, 3, where);
  put(file.get(), "basal_push", H5T_NATIVE_DOUBLE, state.basal_push, 1, where);
  finish_file(file, path, "checkpoint");
}

sph::SolverState read_checkpoint_hdf5(const fs::path& path, std::string* metadata) {
  const std::string where = "checkpoint '" + path.string() + "'";
  Handle file(open_checked(path, "runout-checkpoint", kCheckpointFormatVersion, where), H5Fclose);
  if (metadata != nullptr) *metadata = read_string_attribute(file.get(), "metadata", where);
  sph::SolverState state;
  const auto reals = read_numeric_attribute<double>(file.get(), "status_reals", H5T_NATIVE_DOUBLE, 6, where);
  const auto counts = read_numeric_attribute<unsigned long long>(file.get(), "status_counts", H5T_NATIVE_ULLONG, 10, where);
  state.status.time = reals[0];
  state.status.dt = reals[1];
  state.status.kinetic_energy = reals[2];
  state.status.max_speed = reals[3];
  state.status.mean_neighbours = reals[4];
  state.started = reals[5] != 0.0;
  state.status.steps = counts[0];
  state.status.neighbour_rebuilds = counts[1];
  state.status.wall_corrections = counts[2];
  state.status.terrain_corrections = counts[3];
  state.status.terrain_violations = counts[4];
  state.status.off_terrain = counts[5];
  state.status.departed = counts[6];
  state.status.density_limited = counts[7];
  state.status.terrain_wall_particles = counts[8];
  state.status.peak_terrain_wall_particles = counts[9];
  // Counted since 2026-12-16: a checkpoint from before holds none, and the counts start there.
  if (H5Aexists(file.get(), "terrain_correction_depths") > 0) {
    const auto depths = read_numeric_attribute<unsigned long long>(file.get(), "terrain_correction_depths", H5T_NATIVE_ULLONG,
                                                                    state.status.terrain_correction_depths.size(), where);
    std::copy(depths.begin(), depths.end(), state.status.terrain_correction_depths.begin());
  }
  auto& p = state.particles;
  const std::size_t n = get(file.get(), "position", H5T_NATIVE_DOUBLE, p.position, 3, where);
  const bool lengths_agree =
      get(file.get(), "velocity", H5T_NATIVE_DOUBLE, p.velocity, 3, where) == n &&
      get(file.get(), "acceleration", H5T_NATIVE_DOUBLE, p.acceleration, 3, where) == n &&
      get(file.get(), "mass", H5T_NATIVE_DOUBLE, p.mass, 1, where) == n &&
      get(file.get(), "density", H5T_NATIVE_DOUBLE, p.density, 1, where) == n &&
      get(file.get(), "density_rate", H5T_NATIVE_DOUBLE, p.density_rate, 1, where) == n &&
      get(file.get(), "stress", H5T_NATIVE_DOUBLE, p.stress, 9, where) == n &&
      get(file.get(), "pore_pressure", H5T_NATIVE_DOUBLE, p.pore_pressure, 1, where) == n &&
      get(file.get(), "velocity_gradient", H5T_NATIVE_DOUBLE, p.velocity_gradient, 9, where) == n &&
      get(file.get(), "material", H5T_NATIVE_UINT16, p.material, 1, where) == n &&
      get(file.get(), "kind", H5T_NATIVE_UINT8, p.kind, 1, where) == n &&
      get(file.get(), "wall", H5T_NATIVE_UINT32, p.wall, 1, where) == n &&
      get(file.get(), "id", H5T_NATIVE_UINT32, p.id, 1, where) == n &&
      get(file.get(), "positions_at_build", H5T_NATIVE_DOUBLE, state.positions_at_build, 3, where) == n &&
      get(file.get(), "basal_push", H5T_NATIVE_DOUBLE, state.basal_push, 1, where) == n;
  if (!lengths_agree) throw InputDataError(where + ": arrays of different lengths");
  return state;
}

}  // namespace runout::io
