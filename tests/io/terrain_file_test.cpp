#include <gtest/gtest.h>
#include <hdf5.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataReader.h>

#include <fstream>

#include "runout/core/error.hpp"
#include "runout/io/crs.hpp"
#include "runout/io/terrain_file.hpp"
#include "runout/io/vtk_writer.hpp"
#include "support.hpp"

namespace {

runout::TriangleMesh two_triangles() {
  runout::TriangleMesh mesh;
  mesh.vertices = {{0, 0, 10}, {100, 0, 11}, {100, 50, 12.5}, {0, 50, 9}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  mesh.origin = {412300.0, 2500100.0, 0.0};
  mesh.crs_wkt = runout::io::crs_wkt_from_epsg(32650);
  mesh.vertex_source = {4, 0, 1, 2};
  return mesh;
}

TEST(TerrainFile, RoundTripsEveryField) {
  const auto folder = runout::test::temp_path("terrain_file_round_trip");
  const auto mesh = two_triangles();
  runout::io::write_terrain_hdf5(folder / "t.h5", mesh, "test");
  const auto back = runout::io::read_terrain_hdf5(folder / "t.h5");
  EXPECT_EQ(back.vertices, mesh.vertices);
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(back.origin, mesh.origin);
  EXPECT_EQ(back.vertex_source, mesh.vertex_source);
  EXPECT_TRUE(runout::io::same_crs(back.crs_wkt, mesh.crs_wkt));
}

TEST(TerrainFile, RejectsFilesThatAreNotTerrain) {
  const auto folder = runout::test::temp_path("terrain_file_reject");
  std::ofstream(folder / "text.h5") << "not hdf5";
  EXPECT_THROW(runout::io::read_terrain_hdf5(folder / "text.h5"), runout::InputDataError);
  EXPECT_THROW(runout::io::read_terrain_hdf5(folder / "missing.h5"), runout::InputDataError);
}

/// Replaces the file's crs_wkt attribute by `text`, as a variable-length UTF-8 string (what
/// h5py writes for a Python str).
void rewrite_crs_as_variable_length(const std::filesystem::path& path, const std::string& text) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  H5Adelete(file, "crs_wkt");
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attribute = H5Acreate2(file, "crs_wkt", type, space, H5P_DEFAULT, H5P_DEFAULT);
  const char* value = text.c_str();
  EXPECT_GE(H5Awrite(attribute, type, &value), 0);
  H5Aclose(attribute);
  H5Sclose(space);
  H5Tclose(type);
  H5Fclose(file);
}

// A file edited with h5py holds variable-length strings ("no appropriate function for
// conversion path" before); one whose CRS is garbage is refused naming the file.
TEST(TerrainFile, ReadsVariableLengthStringsAndRefusesAGarbageCrsNamingTheFile) {
  const auto folder = runout::test::temp_path("terrain_file_h5py");
  const auto mesh = two_triangles();
  runout::io::write_terrain_hdf5(folder / "t.h5", mesh, "test");
  rewrite_crs_as_variable_length(folder / "t.h5", mesh.crs_wkt);
  EXPECT_EQ(runout::io::read_terrain_hdf5(folder / "t.h5").crs_wkt, mesh.crs_wkt);
  rewrite_crs_as_variable_length(folder / "t.h5", "not a CRS at all");
  try {
    runout::io::read_terrain_hdf5(folder / "t.h5");
    ADD_FAILURE() << "a garbage CRS was read";
  } catch (const runout::InputDataError& e) {
    EXPECT_NE(std::string(e.what()).find((folder / "t.h5").string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("its crs_wkt attribute is not a CRS"), std::string::npos) << e.what();
  }
}

TEST(VtpWriter, ParaViewReadsBackTheMesh) {
  const auto folder = runout::test::temp_path("vtp_writer");
  const auto mesh = two_triangles();
  runout::io::write_vtp(folder / "t.vtp", mesh, {{"slope_deg", {1, 2, 3, 4}}});
  vtkNew<vtkXMLPolyDataReader> reader;
  reader->SetFileName((folder / "t.vtp").c_str());
  reader->Update();
  vtkPolyData* poly = reader->GetOutput();
  ASSERT_EQ(poly->GetNumberOfPoints(), 4);
  EXPECT_EQ(poly->GetNumberOfPolys(), 2);
  ASSERT_NE(poly->GetPointData()->GetArray("elevation_m"), nullptr);
  EXPECT_DOUBLE_EQ(poly->GetPointData()->GetArray("elevation_m")->GetTuple1(2), 12.5);
  EXPECT_NE(poly->GetPointData()->GetArray("slope_deg"), nullptr);
  EXPECT_NE(poly->GetPointData()->GetArray("vertex_source"), nullptr);
}

}  // namespace
