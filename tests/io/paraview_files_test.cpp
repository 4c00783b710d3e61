// ParaView files of post, read back with VTK's own reader or checked against the
// HDF5 file they describe: rasters as VTK image data, particle files through XDMF.

#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "runout/core/error.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/particle_file.hpp"
#include "runout/io/vtk_writer.hpp"
#include "support.hpp"

namespace {

/// A grid of `columns` x `rows` square cells of `cell` [m] with its north-west corner in UTM 33N.
runout::io::GridGeometry utm_grid(int columns, int rows, double cell) {
  runout::io::GridGeometry grid;
  grid.columns = columns;
  grid.rows = rows;
  grid.cell_width = grid.cell_height = cell;
  grid.origin_x = 348930.0;
  grid.origin_y = 5136280.0;
  return grid;
}

TEST(ImageData, RoundTripsARasterWithItsGeoreference) {
  const auto folder = runout::test::temp_path("vti_round_trip");
  const runout::io::GridGeometry grid = utm_grid(7, 4, 2.5);
  std::vector<double> values(grid.cell_count());
  for (std::size_t k = 0; k < values.size(); ++k) values[k] = 0.25 * static_cast<double>(k);  // exact in float
  const std::array<double, 3> origin{348000.0, 5135000.0, 0.0};
  runout::io::write_image_data_vti(folder / "r.vti", grid, origin, {{"thickness_m", values}});
  const auto back = runout::io::read_image_field_vti(folder / "r.vti", "thickness_m");
  EXPECT_EQ(back.grid.columns, grid.columns);
  EXPECT_EQ(back.grid.rows, grid.rows);
  EXPECT_DOUBLE_EQ(back.grid.origin_x, grid.origin_x);
  EXPECT_DOUBLE_EQ(back.grid.origin_y, grid.origin_y);
  EXPECT_DOUBLE_EQ(back.grid.cell_width, 2.5);
  EXPECT_EQ(back.values, values) << "row 0 is north in both";
  EXPECT_THROW(runout::io::read_image_field_vti(folder / "r.vti", "speed"), runout::InputDataError);
  EXPECT_THROW(runout::io::read_image_field_vti(folder / "none.vti", "thickness_m"), runout::InputDataError);
}

// In world coordinates (vtk_frame "world"): the points carry the CRS's own coordinates and
// origin_m is 0, so that a reader adding origin_m to the points still gets the world, and the
// image lies where the GeoTIFF does.
TEST(VtkFrame, WorldCoordinatesKeepTheGeoreferenceWithAZeroOrigin) {
  const auto folder = runout::test::temp_path("vtk_world");
  runout::io::PointCloud cloud;
  cloud.origin = {348000.0, 5135000.0, 400.0};
  cloud.frame = runout::io::VtkFrame::world;
  cloud.position = {{1.5, 2.25, 3.0}, {-10.0, 20.0, 0.5}};
  cloud.reals = {{"speed_m_s", 1, {1.0, 2.0}}, {"density_kg_m3", 1, {2000.0, 2100.0}}};
  cloud.integers = {{"id", {0, 1}}};
  runout::io::write_point_cloud_vtu(folder / "world.vtu", cloud);
  const auto snapshot = runout::io::read_solver_snapshot_vtu(folder / "world.vtu");
  EXPECT_EQ(snapshot.origin, (std::array<double, 3>{0.0, 0.0, 0.0}));
  ASSERT_EQ(snapshot.position.size(), 2u);
  EXPECT_DOUBLE_EQ(snapshot.position[0][0], 348001.5);
  EXPECT_DOUBLE_EQ(snapshot.position[0][1], 5135002.25);
  EXPECT_DOUBLE_EQ(snapshot.position[1][2], 400.5);
  const runout::io::GridGeometry grid = utm_grid(3, 2, 5.0);
  const std::vector<double> values{1, 2, 3, 4, 5, 6};
  runout::io::write_image_data_vti(folder / "world.vti", grid, cloud.origin, {{"thickness_m", values}}, runout::io::VtkFrame::world);
  const auto back = runout::io::read_image_field_vti(folder / "world.vti", "thickness_m");
  EXPECT_DOUBLE_EQ(back.grid.origin_x, grid.origin_x);
  EXPECT_DOUBLE_EQ(back.grid.origin_y, grid.origin_y);
  EXPECT_EQ(back.values, values);
}

// Every DataItem of the XDMF names a dataset of the particle file with the dimensions stated.
TEST(Xdmf, DescribesEveryDatasetOfTheParticleFiles) {
  const auto folder = runout::test::temp_path("xdmf_particles");
  runout::ParticleSet particles;
  for (int n = 0; n < 5; ++n) {
    particles.position.push_back({1.0 * n, 2.0, 3.0});
    particles.volume.push_back(125.0);
    particles.mass.push_back(2.5e5);
    particles.density.push_back(2000.0);
    particles.material.push_back(0);
    particles.stress.push_back({-1, -1, -2, 0, 0, 0});
    particles.pore_pressure.push_back(-0.5);
  }
  particles.crs_wkt = runout::io::crs_wkt_from_epsg(32649);
  particles.lattice_spacing = 5.0;
  runout::io::write_particles_hdf5(folder / "a.h5", particles, "test");
  runout::io::write_particles_xdmf(folder / "p.xmf", {{0.0, "a.h5", 5}, {200.0, "a.h5", 5}});
  std::ifstream file(folder / "p.xmf");
  std::stringstream text;
  text << file.rdbuf();
  const std::string xml = text.str();
  EXPECT_NE(xml.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xml.find("<Time Value=\"200\"/>"), std::string::npos);
  const std::regex item(R"re(<DataItem Dimensions="(\d+)( (\d+))?" NumberType="\w+" Precision="\d" Format="HDF">([^:]+):/(\w+)</DataItem>)re");
  std::size_t items = 0;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), item); it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    const hid_t h5 = H5Fopen((folder / m[4].str()).c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(h5, 0) << m[4];
    const hid_t dataset = H5Dopen2(h5, m[5].str().c_str(), H5P_DEFAULT);
    ASSERT_GE(dataset, 0) << m[5];
    const hid_t space = H5Dget_space(dataset);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    EXPECT_EQ(dims[0], std::stoul(m[1].str())) << m[5];
    EXPECT_EQ(rank, m[3].matched ? 2 : 1) << m[5];
    if (m[3].matched) {
      EXPECT_EQ(dims[1], std::stoul(m[3].str())) << m[5];
    }
    H5Sclose(space);
    H5Dclose(dataset);
    H5Fclose(h5);
    ++items;
  }
  EXPECT_EQ(items, 14u) << "2 steps x (position + 6 fields)";
}

}  // namespace
