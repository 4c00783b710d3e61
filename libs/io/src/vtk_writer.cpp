#include "runout/io/vtk_writer.hpp"

#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkImageData.h>
#include <vtkIntArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkUnsignedCharArray.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLPolyDataWriter.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLImageDataWriter.h>
#include <vtkXMLUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"

namespace runout::io {

namespace {

/// Adds the origin (so ParaView users can recover world coordinates) and writes the file
/// with `TWriter` (a VTK XML writer).
/// \param[in] fast_compression LZ4 instead of zlib: ~4x faster to write for millions of
/// particles, files ~30% larger; ParaView reads both.
template <typename TWriter>
void write_xml(const std::filesystem::path& path, vtkDataObject* data, const std::array<double, 3>& world_origin, bool fast_compression) {
  vtkNew<vtkDoubleArray> origin;
  origin->SetName("origin_m");
  origin->SetNumberOfValues(3);
  for (int k = 0; k < 3; ++k) origin->SetValue(k, world_origin[k]);
  data->GetFieldData()->AddArray(origin);
  vtkNew<TWriter> writer;
  // VTK writes into memory and the bytes go out through the project's checked write: VTK's
  // own file path crashes on a full disk (vtkXMLUnstructuredDataWriter frees its position
  // arrays twice after a failed write) and prints a dozen lines where one is wanted.
  writer->WriteToOutputStringOn();
  writer->SetInputData(data);
  writer->SetDataModeToBinary();
  if (fast_compression) writer->SetCompressorTypeToLZ4();
  else writer->SetCompressorTypeToZLib();
  if (writer->Write() != 1) throw Error("VTK file '" + path.string() + "': VTK could not encode it");
  core::write_file(path, writer->GetOutputString(), "VTK file");
}

/// What is added to a local-frame point to write it in `frame`: the origin for world
/// coordinates, nothing for the local frame. The file's origin_m is the origin less it.
std::array<double, 3> frame_shift(VtkFrame frame, const std::array<double, 3>& origin) {
  return frame == VtkFrame::world ? origin : std::array<double, 3>{0.0, 0.0, 0.0};
}

std::array<double, 3> minus(const std::array<double, 3>& a, const std::array<double, 3>& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

void write_poly_data(const std::filesystem::path& path, vtkPolyData* poly, const std::array<double, 3>& world_origin,
                     bool fast_compression) {
  write_xml<vtkXMLPolyDataWriter>(path, poly, world_origin, fast_compression);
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

void write_vtp(const std::filesystem::path& path, const TriangleMesh& mesh, const std::vector<PointScalars>& extra, VtkFrame frame) {
  const std::array<double, 3> shift = frame_shift(frame, mesh.origin);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.vertices.size()));
  vtkNew<vtkDoubleArray> elevation;
  elevation->SetName("elevation_m");
  elevation->SetNumberOfValues(static_cast<vtkIdType>(mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    points->SetPoint(static_cast<vtkIdType>(i), v[0] + shift[0], v[1] + shift[1], v[2] + shift[2]);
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
  write_poly_data(path, poly, minus(mesh.origin, shift), false);
}

void write_particles_vtp(const std::filesystem::path& path, const ParticleSet& particles, VtkFrame frame) {
  const std::size_t count = particles.size();
  const std::array<double, 3> shift = frame_shift(frame, particles.origin);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(count));
  for (std::size_t i = 0; i < count; ++i)
    points->SetPoint(static_cast<vtkIdType>(i), particles.position[i][0] + shift[0], particles.position[i][1] + shift[1],
                     particles.position[i][2] + shift[2]);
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
  data->AddArray(double_array("stress_Pa", 6, particles.stress.data()->data(), count));
  data->AddArray(double_array("pore_pressure_Pa", 1, particles.pore_pressure.data(), count));
  vtkNew<vtkIntArray> material;
  material->SetName("material");
  material->SetNumberOfValues(static_cast<vtkIdType>(count));
  for (std::size_t i = 0; i < count; ++i) material->SetValue(static_cast<vtkIdType>(i), particles.material[i]);
  data->AddArray(material);
  write_poly_data(path, poly, minus(particles.origin, shift), true);
}

void write_point_cloud_vtu(const std::filesystem::path& path, const PointCloud& cloud) {
  const std::size_t count = cloud.position.size();
  const std::array<double, 3> shift = frame_shift(cloud.frame, cloud.origin);
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(count));
  for (std::size_t n = 0; n < count; ++n) {
    const auto& x = cloud.position[n];
    points->SetPoint(static_cast<vtkIdType>(n), x[0] + shift[0], x[1] + shift[1], x[2] + shift[2]);
  }
  // One VTK_VERTEX cell per point.
  vtkNew<vtkCellArray> vertices;
  vertices->AllocateExact(static_cast<vtkIdType>(count), static_cast<vtkIdType>(count));
  for (std::size_t n = 0; n < count; ++n) {
    const vtkIdType cell = static_cast<vtkIdType>(n);
    vertices->InsertNextCell(1, &cell);
  }
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(points);
  grid->SetCells(VTK_VERTEX, vertices);
  auto* data = grid->GetPointData();
  for (const auto& array : cloud.reals) {
    if (array.values.size() != count * static_cast<std::size_t>(array.components))
      throw Error("vtu '" + path.string() + "': field " + array.name + " has the wrong length");
    data->AddArray(double_array(array.name.c_str(), array.components, array.values.data(), count));
  }
  for (const auto& [name, values] : cloud.integers) {
    if (values.size() != count) throw Error("vtu '" + path.string() + "': field " + name + " has the wrong length");
    vtkNew<vtkIntArray> array;
    array->SetName(name.c_str());
    array->SetNumberOfValues(static_cast<vtkIdType>(count));
    for (std::size_t n = 0; n < count; ++n) array->SetValue(static_cast<vtkIdType>(n), values[n]);
    data->AddArray(array);
  }
  vtkNew<vtkDoubleArray> time;
  time->SetName("time_s");
  time->SetNumberOfValues(1);
  time->SetValue(0, cloud.time_s);
  grid->GetFieldData()->AddArray(time);
  write_xml<vtkXMLUnstructuredGridWriter>(path, grid, minus(cloud.origin, shift), true);
}

SolverSnapshot read_solver_snapshot_vtu(const std::filesystem::path& path) {
  const std::string where = "snapshot '" + path.string() + "'";
  if (!std::filesystem::exists(path)) throw InputDataError(where + ": missing");
  vtkObject::GlobalWarningDisplayOff();  // the error below is the one line the user sees
  vtkNew<vtkXMLUnstructuredGridReader> reader;
  if (!reader->CanReadFile(path.c_str())) throw InputDataError(where + ": is not a VTK unstructured grid file");
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkUnstructuredGrid* poly = reader->GetOutput();
  if (reader->GetErrorCode() != 0 || poly == nullptr || poly->GetPoints() == nullptr) throw InputDataError(where + ": VTK cannot read it");
  const auto field = [&](vtkFieldData* data, const char* name, int components) {
    vtkDataArray* array = data->GetArray(name);
    if (array == nullptr || array->GetNumberOfComponents() != components) throw InputDataError(where + ": has no " + name + " array");
    return array;
  };
  SolverSnapshot snapshot;
  vtkDataArray* time = field(poly->GetFieldData(), "time_s", 1);
  vtkDataArray* origin = poly->GetFieldData()->GetArray("origin_m");
  if (origin == nullptr || origin->GetNumberOfTuples() * origin->GetNumberOfComponents() != 3)
    throw InputDataError(where + ": has no origin_m");
  snapshot.time_s = time->GetComponent(0, 0);
  for (int d = 0; d < 3; ++d) snapshot.origin[d] = origin->GetComponent(d, 0);
  const vtkIdType count = poly->GetNumberOfPoints();
  vtkDataArray* speed = field(poly->GetPointData(), "speed_m_s", 1);
  vtkDataArray* density = field(poly->GetPointData(), "density_kg_m3", 1);
  vtkDataArray* id = field(poly->GetPointData(), "id", 1);
  for (vtkIdType n = 0; n < count; ++n) {
    double x[3];
    poly->GetPoint(n, x);
    snapshot.position.push_back({x[0], x[1], x[2]});
    snapshot.speed.push_back(speed->GetComponent(n, 0));
    snapshot.density.push_back(density->GetComponent(n, 0));
    snapshot.id.push_back(static_cast<std::uint32_t>(id->GetComponent(n, 0)));
  }
  vtkPointData* data = poly->GetPointData();
  for (int a = 0; a < data->GetNumberOfArrays(); ++a) {
    vtkDataArray* array = data->GetArray(a);
    if (array == nullptr || array->GetNumberOfComponents() != 1 || array->GetName() == nullptr) continue;
    const std::string name = array->GetName();
    if (name == "speed_m_s" || name == "density_kg_m3" || name == "id" || name == "material") continue;
    std::vector<double> values(static_cast<std::size_t>(count));
    for (vtkIdType n = 0; n < count; ++n) values[static_cast<std::size_t>(n)] = array->GetComponent(n, 0);
    snapshot.scalars.emplace_back(name, std::move(values));
  }
  return snapshot;
}

void write_image_data_vti(const std::filesystem::path& path, const GridGeometry& grid, const std::array<double, 3>& origin,
                          const std::vector<PointScalars>& fields, VtkFrame frame) {
  const std::array<double, 3> written_origin = minus(origin, frame_shift(frame, origin));
  vtkNew<vtkImageData> image;
  // VTK's rows run south to north: cell centres from the south-west one, in the local frame.
  image->SetDimensions(grid.columns, grid.rows, 1);
  image->SetSpacing(grid.cell_width, grid.cell_height, 1.0);
  image->SetOrigin(grid.centre_x(0) - written_origin[0], grid.centre_y(grid.rows - 1) - written_origin[1], 0.0);
  for (const auto& [name, values] : fields) {
    if (values.size() != grid.cell_count()) throw Error("vti '" + path.string() + "': field " + name + " has the wrong length");
    vtkNew<vtkFloatArray> array;
    array->SetName(name.c_str());
    array->SetNumberOfValues(static_cast<vtkIdType>(values.size()));
    for (int row = 0; row < grid.rows; ++row)
      for (int column = 0; column < grid.columns; ++column)
        array->SetValue(static_cast<vtkIdType>(grid.rows - 1 - row) * grid.columns + column,
                        static_cast<float>(values[grid.index(column, row)]));
    image->GetPointData()->AddArray(array);
  }
  write_xml<vtkXMLImageDataWriter>(path, image, written_origin, false);
}

ImageField read_image_field_vti(const std::filesystem::path& path, const std::string& name) {
  const std::string where = "image '" + path.string() + "'";
  vtkObject::GlobalWarningDisplayOff();
  vtkNew<vtkXMLImageDataReader> reader;
  if (!std::filesystem::exists(path) || !reader->CanReadFile(path.c_str())) throw InputDataError(where + ": missing or not VTK image data");
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  vtkDataArray* array = image == nullptr ? nullptr : image->GetPointData()->GetArray(name.c_str());
  vtkDataArray* origin = image == nullptr ? nullptr : image->GetFieldData()->GetArray("origin_m");
  if (array == nullptr || origin == nullptr) throw InputDataError(where + ": has no " + name + " or origin_m array");
  int dimensions[3];
  double spacing[3], corner[3];
  image->GetDimensions(dimensions);
  image->GetSpacing(spacing);
  image->GetOrigin(corner);
  ImageField field;
  field.grid.columns = dimensions[0];
  field.grid.rows = dimensions[1];
  field.grid.cell_width = spacing[0];
  field.grid.cell_height = spacing[1];
  field.grid.origin_x = corner[0] + origin->GetComponent(0, 0) - 0.5 * spacing[0];
  field.grid.origin_y = corner[1] + origin->GetComponent(1, 0) + (dimensions[1] - 0.5) * spacing[1];
  field.values.resize(field.grid.cell_count());
  for (int row = 0; row < field.grid.rows; ++row)
    for (int column = 0; column < field.grid.columns; ++column)
      field.values[field.grid.index(column, row)] =
          array->GetComponent(static_cast<vtkIdType>(field.grid.rows - 1 - row) * field.grid.columns + column, 0);
  return field;
}

void write_pvd(const std::filesystem::path& path, const std::vector<CollectionEntry>& entries) {
  std::ostringstream file;
  file << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n";
  char time[32];
  for (const auto& entry : entries) {
    std::snprintf(time, sizeof time, "%.9g", entry.time_s);
    file << "    <DataSet timestep=\"" << time << "\" part=\"0\" file=\"" << entry.file << "\"/>\n";
  }
  file << "  </Collection>\n</VTKFile>\n";
  core::write_file(path, file.str(), "pvd");
}

std::vector<CollectionEntry> read_pvd(const std::filesystem::path& path) {
  const std::string where = "collection '" + path.string() + "'";
  std::ifstream file(path);
  if (!file) throw InputDataError(where + ": is missing");
  std::stringstream text;
  text << file.rdbuf();
  const std::string content = text.str();
  if (content.find("<VTKFile type=\"Collection\"") == std::string::npos) throw InputDataError(where + ": is not a ParaView collection");
  std::vector<CollectionEntry> entries;
  const std::regex data_set(R"re(<DataSet\s+timestep="([^"]*)"[^>]*\sfile="([^"]*)")re");
  for (auto match = std::sregex_iterator(content.begin(), content.end(), data_set); match != std::sregex_iterator(); ++match) {
    CollectionEntry entry;
    const std::string time = (*match)[1].str();
    char* end = nullptr;
    entry.time_s = std::strtod(time.c_str(), &end);
    if (time.empty() || *end != '\0' || !std::isfinite(entry.time_s))
      throw InputDataError(where + ": timestep '" + time + "' is not a number");
    entry.file = (*match)[2].str();
    if (entry.file.empty() || entry.file.find('/') != std::string::npos || entry.file == "." || entry.file == "..")
      throw InputDataError(where + ": file '" + entry.file + "' is not a plain name in the collection's folder");
    entries.push_back(std::move(entry));
  }
  return entries;
}

}  // namespace runout::io
