#include "runout/io/vtk_writer.hpp"

#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkStringArray.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLPolyDataWriter.h>

#include "runout/core/error.hpp"

namespace runout::io {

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
  // The origin travels with the file so a ParaView user can recover world coordinates.
  vtkNew<vtkDoubleArray> origin;
  origin->SetName("origin_m");
  origin->SetNumberOfValues(3);
  for (int k = 0; k < 3; ++k) origin->SetValue(k, mesh.origin[k]);
  poly->GetFieldData()->AddArray(origin);

  vtkNew<vtkXMLPolyDataWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(poly);
  writer->SetDataModeToBinary();
  writer->SetCompressorTypeToZLib();
  if (writer->Write() != 1) throw Error("vtp '" + path.string() + "': VTK could not write the file");
}

}  // namespace runout::io
