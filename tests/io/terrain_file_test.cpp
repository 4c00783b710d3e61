#include <gtest/gtest.h>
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
