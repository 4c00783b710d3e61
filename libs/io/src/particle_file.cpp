#include "runout/io/particle_file.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "hdf5_support.hpp"
#include "runout/core/files.hpp"

namespace runout::io {

namespace fs = std::filesystem;
using namespace hdf5;

void write_particles_hdf5(const fs::path& path, const ParticleSet& particles, const std::string& created_by) {
  const std::string where = "particle file '" + path.string() + "'";
  Handle file(create_file(path, where), H5Fclose);
  write_header(file.get(), "runout-particles", kParticleFormatVersion, created_by, where);
  write_numeric_attribute(file.get(), "origin", H5T_NATIVE_DOUBLE, 3, particles.origin.data(), where);
  write_string_attribute(file.get(), "crs_wkt", particles.crs_wkt, where);
  write_numeric_attribute(file.get(), "lattice_spacing_m", H5T_NATIVE_DOUBLE, 1, &particles.lattice_spacing, where);
  if (!particles.material_table.empty()) write_string_attribute(file.get(), "material_table", particles.material_table, where);
  const hsize_t count = particles.size();
  write_dataset(file.get(), "position", H5T_NATIVE_DOUBLE, {count, 3}, particles.position.data(), where);
  write_dataset(file.get(), "volume", H5T_NATIVE_DOUBLE, {count}, particles.volume.data(), where);
  write_dataset(file.get(), "mass", H5T_NATIVE_DOUBLE, {count}, particles.mass.data(), where);
  write_dataset(file.get(), "density", H5T_NATIVE_DOUBLE, {count}, particles.density.data(), where);
  write_dataset(file.get(), "initial_solid_fraction", H5T_NATIVE_DOUBLE, {count}, particles.initial_solid_fraction.data(), where);
  write_dataset(file.get(), "material", H5T_NATIVE_INT32, {count}, particles.material.data(), where);
  write_dataset(file.get(), "stress", H5T_NATIVE_DOUBLE, {count, 6}, particles.stress.data(), where);
  write_dataset(file.get(), "pore_pressure", H5T_NATIVE_DOUBLE, {count}, particles.pore_pressure.data(), where);
  if (!particles.departed.empty()) {
    if (particles.departed.size() != count) throw Error(where + ": departed flags for " + std::to_string(particles.departed.size()) + " of " + std::to_string(count) + " particles");
    write_dataset(file.get(), "departed", H5T_NATIVE_UINT8, {count}, particles.departed.data(), where);
  }
  finish_file(file, path, "particle file");
}

namespace {
template <typename T, std::size_t N>
void unflatten(const std::vector<double>& flat, std::vector<std::array<T, N>>& out) {
  out.resize(flat.size() / N);
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::size_t k = 0; k < N; ++k) out[i][k] = flat[N * i + k];
}
}  // namespace

ParticleSet read_particles_hdf5(const fs::path& path) {
  const std::string where = "particle file '" + path.string() + "'";
  Handle file(open_checked(path, "runout-particles", kParticleFormatVersion, where), H5Fclose);
  ParticleSet particles;
  const auto origin = read_numeric_attribute<double>(file.get(), "origin", H5T_NATIVE_DOUBLE, 3, where);
  particles.origin = {origin[0], origin[1], origin[2]};
  particles.crs_wkt = read_string_attribute(file.get(), "crs_wkt", where);
  particles.lattice_spacing = read_numeric_attribute<double>(file.get(), "lattice_spacing_m", H5T_NATIVE_DOUBLE, 1, where)[0];
  if (H5Aexists(file.get(), "material_table") > 0) particles.material_table = read_string_attribute(file.get(), "material_table", where);
  std::vector<double> flat;
  const std::size_t count = read_dataset(file.get(), "position", H5T_NATIVE_DOUBLE, 3, flat, where);
  unflatten(flat, particles.position);
  read_dataset(file.get(), "stress", H5T_NATIVE_DOUBLE, 6, flat, where);
  unflatten(flat, particles.stress);
  read_dataset(file.get(), "volume", H5T_NATIVE_DOUBLE, 0, particles.volume, where);
  read_dataset(file.get(), "mass", H5T_NATIVE_DOUBLE, 0, particles.mass, where);
  read_dataset(file.get(), "density", H5T_NATIVE_DOUBLE, 0, particles.density, where);
  read_dataset(file.get(), "initial_solid_fraction", H5T_NATIVE_DOUBLE, 0, particles.initial_solid_fraction, where);
  read_dataset(file.get(), "material", H5T_NATIVE_INT32, 0, particles.material, where);
  read_dataset(file.get(), "pore_pressure", H5T_NATIVE_DOUBLE, 0, particles.pore_pressure, where);
  if (H5Lexists(file.get(), "departed", H5P_DEFAULT) > 0) read_dataset(file.get(), "departed", H5T_NATIVE_UINT8, 0, particles.departed, where);
  const bool lengths_agree = (particles.departed.empty() || particles.departed.size() == count) && particles.stress.size() == count && particles.volume.size() == count &&
                             particles.mass.size() == count && particles.density.size() == count &&
                             particles.initial_solid_fraction.size() == count && particles.material.size() == count &&
                             particles.pore_pressure.size() == count;
  if (!lengths_agree) throw InputDataError(where + ": datasets have different lengths");
  for (std::size_t i = 0; i < count; ++i) {
    bool finite = std::isfinite(particles.volume[i]) && std::isfinite(particles.mass[i]) &&
                  std::isfinite(particles.density[i]) && std::isfinite(particles.pore_pressure[i]);
    for (const double x : particles.position[i]) finite = finite && std::isfinite(x);
    for (const double s : particles.stress[i]) finite = finite && std::isfinite(s);
    if (!finite) throw InputDataError(where + ": particle " + std::to_string(i) + " has a non-finite value");
    if (!(particles.volume[i] > 0) || !(particles.mass[i] > 0))
      throw InputDataError(where + ": particle " + std::to_string(i) + " has no volume or mass");
  }
  return particles;
}

void write_particles_xdmf(const fs::path& path, const std::vector<XdmfParticleStep>& steps) {
  std::ostringstream file;
  file << "<?xml version=\"1.0\"?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
       << "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  char time[32];
  for (const auto& step : steps) {
    const std::string n = std::to_string(step.count);
    const auto item = [&](const char* dataset, const char* type, int precision, int components) {
      std::ostringstream text;
      text << "     <DataItem Dimensions=\"" << n;
      if (components > 1) text << ' ' << components;
      text << "\" NumberType=\"" << type
           << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << step.file << ":/" << dataset << "</DataItem>\n";
      return text.str();
    };
    std::snprintf(time, sizeof time, "%.9g", step.time_s);
    file << "   <Grid Name=\"t" << time << "\" GridType=\"Uniform\">\n    <Time Value=\"" << time << "\"/>\n"
         << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
         << "    <Geometry GeometryType=\"XYZ\">\n" << item("position", "Float", 8, 3) << "    </Geometry>\n";
    struct Field {
      const char *dataset, *type, *kind;
      int precision, components;
    };
    for (const Field& f : {Field{"volume", "Float", "Scalar", 8, 1}, Field{"mass", "Float", "Scalar", 8, 1}, Field{"density", "Float", "Scalar", 8, 1},
                           Field{"initial_solid_fraction", "Float", "Scalar", 8, 1}, Field{"material", "Int", "Scalar", 4, 1},
                           Field{"stress", "Float", "Tensor6", 8, 6}, Field{"pore_pressure", "Float", "Scalar", 8, 1}})
      file << "    <Attribute Name=\"" << f.dataset << "\" AttributeType=\"" << f.kind << "\" Center=\"Node\">\n"
           << item(f.dataset, f.type, f.precision, f.components) << "    </Attribute>\n";
    file << "   </Grid>\n";
  }
  file << "  </Grid>\n </Domain>\n</Xdmf>\n";
  core::write_file(path, file.str(), "xdmf");
}

}  // namespace runout::io
