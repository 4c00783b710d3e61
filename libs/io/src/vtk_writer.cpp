#include "runout/io/vtk_writer.hpp"

#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLPolyDataWriter.h>

#include <algorithm>

#include "runout/core/error.hpp"

namespace runout::io {

namespace {

/// Adds the origin (so ParaView users can recover world coordinates) and writes the file.
/// \param[in] fast_compression LZ4 instead of zlib: ~4x faster to write for millions of
/// particles, files ~30% larger; ParaView reads both.
void write_poly_data(const std::filesystem::path& path, vtkPolyData* poly, const std::array<double, 3>& world_origin,
                     bool fast_compression) {
  vtkNew<vtkDoubleArray> origin;
  origin->SetName("origin_m");
  origin->SetNumberOfValues(3);
  for (int k = 0; k < 3; ++k) origin->SetValue(k, world_origin[k]);
  poly->GetFieldData()->AddArray(origin);
  vtkNew<vtkXMLPolyDataWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(poly);
  writer->SetDataModeToBinary();
  if (fast_compression) writer->SetCompressorTypeToLZ4();
  else writer->SetCompressorTypeToZLib();
  if (writer->Write() != 1) throw Error("vtp '" + path.string() + "': VTK could not write the file");
}

/// A named double array of `components` per tuple, filled from `values` (size = tuples * components).
vtkSmartPointer<vtkDoubleArray> double_array(const char* name, int components, const double* values, std::size_t tuples) {
  auto array = vtkSmartPointer<vtkDoubleArray>::New();
  array->SetName(name);
  array->SetNumberOfComponents(components);
  array->SetNumberOfTuples(static_cast<vtkIdType>(tuples));
  std::copy(values, values + tuples * components, array->GetPointer(0));
  return array;
}

}  // namespace

void write_vtp(const std::filesystem::path& path, const TriangleMesh& mesh, const std::vector<PointScalars>& extra) {
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.vertices.size()));
  vtkNew<vtkDoubleArray> elevation;
  elevation->SetName("elevation_m");
  elevation->SetNumberOfValues(static_cast<vtkIdType>(mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    points->SetPoint(static_cast<vtkIdType>(i), v[0], v[1], v[2]);
    elevation->SetValue(static_cast<vtkIdType>(i), v[2] + mesh.origin[2]);
  }
  vtkNew<vtkCellArray> cells;
  cells->AllocateExact(static_cast<vtkIdType>(mesh.triangles.size()), static_cast<vtkIdType>(3 * mesh.triangles.size()));
  for (const auto& triangle : mesh.triangles) {
    const vtkIdType ids[3] = {triangle[0], triangle[1], triangle[2]};
    cells->InsertNextCell(3, ids);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetPolys(cells);
  poly->GetPointData()->AddArray(elevation);
  if (mesh.vertex_source.size() == mesh.vertices.size()) {
    vtkNew<vtkUnsignedCharArray> source;
    source->SetName("vertex_source");
    source->SetNumberOfValues(static_cast<vtkIdType>(mesh.vertex_source.size()));
    for (std::size_t i = 0; i < mesh.vertex_source.size(); ++i) source->SetValue(static_cast<vtkIdType>(i), mesh.vertex_source[i]);
    poly->GetPointData()->AddArray(source);
  }
  for (const auto& [name, values] : extra) {
    if (values.size() != mesh.vertices.size()) throw Error("vtp '" + path.string() + "': array " + name + " has the wrong length");
    vtkNew<vtkDoubleArray> array;
    array->SetName(name.c_str());
    array->SetNumberOfValues(static_cast<vtkIdType>(values.size()));
    for (std::size_t i = 0; i < values.size(); ++i) array->SetValue(static_cast<vtkIdType>(i), values[i]);
    poly->GetPointData()->AddArray(array);
  }
  write_poly_data(path, poly, mesh.origin, false);
}

void write_particles_vtp(const std::filesystem::path& path, const ParticleSet& particles) {
  const std::size_t count = particles.size();
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(count));
  for (std::size_t i = 0; i < count; ++i)
    points->SetPoint(static_cast<vtkIdType>(i), particles.position[i][0], particles.position[i][1], particles.position[i][2]);
  vtkNew<vtkCellArray> vertices;
  vertices->AllocateExact(static_cast<vtkIdType>(count), static_cast<vtkIdType>(count));
  for (std::size_t i = 0; i < count; ++i) {
    const vtkIdType id = static_cast<vtkIdType>(i);
    vertices->InsertNextCell(1, &id);
  }
  vtkNew<vtkPolyData> poly;
  poly->SetPoints(points);
  poly->SetVerts(vertices);
  auto* data = poly->GetPointData();
  data->AddArray(double_array("volume_m3", 1, particles.volume.data(), count));
  data->AddArray(double_array("mass_kg", 1, particles.mass.data(), count));
  data->AddArray(double_array("density_kg_m3", 1, particles.density.data(), count));
  data->AddArray(double_array("m0", 1, particles.initial_solid_fraction.data(), count));
  data->AddArray(double_array("stress_Pa", 6, particles.stress.data()->data(), count));
  data->AddArray(double_array("pore_pressure_Pa", 1, particles.pore_pressure.data(), count));
  vtkNew<vtkIntArray> material;
  material->SetName("material");
  material->SetNumberOfValues(static_cast<vtkIdType>(count));
  for (std::size_t i = 0; i < count; ++i) material->SetValue(static_cast<vtkIdType>(i), particles.material[i]);
  data->AddArray(material);
  write_poly_data(path, poly, particles.origin, true);
}

}  // namespace runout::io
