#include "runout/io/polygons.hpp"

#include <cpl_string.h>
#include <gdal_alg.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "runout/core/error.hpp"
#include "runout/io/vector.hpp"
#include "gdal_support.hpp"

namespace runout::io {

namespace {

using GeometryPtr = std::unique_ptr<OGRGeometry, void (*)(OGRGeometry*)>;
void destroy(OGRGeometry* g) { OGRGeometryFactory::destroyGeometry(g); }
GeometryPtr own(OGRGeometry* g) { return GeometryPtr(g, destroy); }


std::string to_wkt(const OGRGeometry& geometry) {
  char* text = nullptr;
  geometry.exportToWkt(&text);
  std::string wkt(text);
  CPLFree(text);
  return wkt;
}

double area_of(const OGRGeometry* g) {
  if (g == nullptr || g->IsEmpty()) return 0.0;
  const auto type = wkbFlatten(g->getGeometryType());
  if (type == wkbPolygon) return g->toPolygon()->get_Area();
  if (type == wkbMultiPolygon) return g->toMultiPolygon()->get_Area();
  if (type == wkbGeometryCollection) return g->toGeometryCollection()->get_Area();
  return 0.0;
}

/// Boundary sample points of `g` at most `step` apart (every vertex kept), each with the
/// length of boundary it stands for.
void sample_boundary(const OGRGeometry* g, double step, std::vector<std::array<double, 3>>& samples) {
  const auto add_ring = [&](const OGRLinearRing* ring) {
    for (int k = 0; k + 1 < ring->getNumPoints(); ++k) {
      const double x0 = ring->getX(k), y0 = ring->getY(k), x1 = ring->getX(k + 1), y1 = ring->getY(k + 1);
      const double length = std::hypot(x1 - x0, y1 - y0);
      const int pieces = std::max(1, static_cast<int>(std::ceil(length / step)));
      // Midpoints of equal pieces: the midpoint rule for the mean distance along the edge.
      for (int p = 0; p < pieces; ++p) {
        const double t = (p + 0.5) / pieces;
        samples.push_back({x0 + t * (x1 - x0), y0 + t * (y1 - y0), length / pieces});
      }
      samples.push_back({x0, y0, 0.0});  // the vertex itself, for the largest distance
    }
  };
  const auto add_polygon = [&](const OGRPolygon* polygon) {
    add_ring(polygon->getExteriorRing());
    for (int r = 0; r < polygon->getNumInteriorRings(); ++r) add_ring(polygon->getInteriorRing(r));
  };
  const auto type = wkbFlatten(g->getGeometryType());
  if (type == wkbPolygon) add_polygon(g->toPolygon());
  else
    for (const auto* part : *g->toMultiPolygon()) add_polygon(part);
}

OGRSpatialReference spatial_reference(const std::string& crs) {
  OGRSpatialReference srs;
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  if (srs.SetFromUserInput(crs.c_str()) != OGRERR_NONE) throw InputDataError("the CRS '" + crs.substr(0, 60) + "' is not valid");
  return srs;
}

}  // namespace

std::string polygon_wkt_of_rings(const std::vector<std::vector<std::array<double, 3>>>& rings) {
  GeometryPtr result = own(new OGRPolygon());
  for (const auto& ring : rings) {
    if (ring.size() < 3) continue;
    auto* linear = new OGRLinearRing();
    for (const auto& p : ring) linear->addPoint(p[0], p[1]);
    linear->closeRings();
    auto* polygon = new OGRPolygon();
    polygon->addRingDirectly(linear);
    // Even-odd: each ring toggles what it covers.
    GeometryPtr toggled = own(result->SymDifference(polygon));
    delete polygon;
    if (!toggled) throw std::invalid_argument("outline: its rings could not be combined (self-crossing?)");
    result = std::move(toggled);
  }
  return to_wkt(*result);
}

std::vector<PlanRing> rings_of_polygon_wkt(const std::string& wkt) {
  std::vector<PlanRing> rings;
  if (wkt.empty()) return rings;
  OGRGeometry* geometry = nullptr;
  const char* cursor = wkt.c_str();
  if (OGRGeometryFactory::createFromWkt(&cursor, nullptr, &geometry) != OGRERR_NONE || geometry == nullptr)
    throw std::invalid_argument("outline: not WKT");
  const GeometryPtr owner = own(geometry);
  const auto add_polygon = [&](const OGRPolygon* polygon) {
    for (int k = -1; k < polygon->getNumInteriorRings(); ++k) {
      const OGRLinearRing* ring = k < 0 ? polygon->getExteriorRing() : polygon->getInteriorRing(k);
      if (ring == nullptr) continue;
      PlanRing points;
      for (int p = 0; p < ring->getNumPoints(); ++p) points.push_back({ring->getX(p), ring->getY(p)});
      rings.push_back(std::move(points));
    }
  };
  const OGRwkbGeometryType type = wkbFlatten(geometry->getGeometryType());
  if (type == wkbPolygon) {
    add_polygon(geometry->toPolygon());
  } else if (type == wkbMultiPolygon || type == wkbGeometryCollection) {
    for (const OGRGeometry* part : *geometry->toGeometryCollection())
      if (wkbFlatten(part->getGeometryType()) == wkbPolygon) add_polygon(part->toPolygon());
  } else {
    throw std::invalid_argument("outline: not a polygon");
  }
  return rings;
}

struct PolygonGeometry::Geometry {
  GeometryPtr ogr{nullptr, destroy};
};

PolygonGeometry::PolygonGeometry(const std::string& wkt, const std::string& what) : geometry_(std::make_unique<Geometry>()) {
  OGRGeometry* geometry = nullptr;
  if (OGRGeometryFactory::createFromWkt(wkt.c_str(), nullptr, &geometry) != OGRERR_NONE || geometry == nullptr)
    throw std::invalid_argument(what + ": not WKT");
  geometry_->ogr = own(geometry);
  const auto type = wkbFlatten(geometry->getGeometryType());
  if (type != wkbPolygon && type != wkbMultiPolygon) throw std::invalid_argument(what + ": not a polygon");
}

PolygonGeometry::~PolygonGeometry() = default;
PolygonGeometry::PolygonGeometry(PolygonGeometry&&) noexcept = default;
PolygonGeometry& PolygonGeometry::operator=(PolygonGeometry&&) noexcept = default;

double PolygonGeometry::area() const { return area_of(geometry_->ogr.get()); }

double PolygonGeometry::intersection_area(const PolygonGeometry& other) const {
  const GeometryPtr both = own(geometry_->ogr->Intersection(other.geometry_->ogr.get()));
  return area_of(both.get());
}

std::pair<double, double> PolygonGeometry::boundary_distances_to(const PolygonGeometry& other, double step) const {
  std::vector<std::array<double, 3>> samples;
  sample_boundary(geometry_->ogr.get(), step, samples);
  const GeometryPtr boundary = own(other.geometry_->ogr->Boundary());
  double largest = 0.0, weighted = 0.0, length = 0.0;
  for (const auto& s : samples) {
    OGRPoint point(s[0], s[1]);
    const double d = boundary->Distance(&point);
    largest = std::max(largest, d);
    weighted += d * s[2];
    length += s[2];
  }
  return {largest, length > 0 ? weighted / length : 0.0};
}

namespace {

/// What a vector driver is given for a new layer: GeoJSON is written as RFC 7946 has it (WGS 84
/// longitude/latitude, which GDAL reprojects each feature to, and no `crs` member); other
/// formats keep the working CRS.
CPLStringList layer_options(const std::string& driver_name) {
  CPLStringList options;
  if (driver_name == "GeoJSON") options.SetNameValue("RFC7946", "YES");
  return options;
}

}  // namespace

void write_polygon_features(const std::filesystem::path& path, const char* driver_name, const std::string& layer_name, const std::string& crs,
                            const std::vector<PolygonFeature>& features, const std::string& what) {
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driver_name);
  if (driver == nullptr) throw Error(what + ": GDAL has no " + driver_name + " driver");
  MemoryFile memory(std::string(".") + driver_name);
  DatasetPtr out(driver->Create(memory.name().c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (!out) throw Error(what + " '" + path.string() + "': cannot create it");
  OGRSpatialReference srs = spatial_reference(crs);
  OGRLayer* layer = out->CreateLayer(layer_name.c_str(), &srs, wkbPolygon, layer_options(driver_name).List());
  if (layer == nullptr) throw Error(what + " '" + path.string() + "': cannot create the layer " + layer_name);
  if (!features.empty())
    for (const auto& [name, value] : features.front().attributes) {
      const OGRFieldType type = std::holds_alternative<long long>(value) ? OFTInteger64
                                : std::holds_alternative<double>(value)  ? OFTReal
                                                                         : OFTString;
      OGRFieldDefn field(name.c_str(), type);
      if (layer->CreateField(&field) != OGRERR_NONE) throw Error(what + " '" + path.string() + "': cannot create the field " + name);
    }
  for (const PolygonFeature& source : features) {
    OGRFeature feature(layer->GetLayerDefn());
    for (const auto& [name, value] : source.attributes) {
      if (const auto* integer = std::get_if<long long>(&value)) feature.SetField(name.c_str(), static_cast<GIntBig>(*integer));
      else if (const auto* real = std::get_if<double>(&value)) feature.SetField(name.c_str(), *real);
      else feature.SetField(name.c_str(), std::get<std::string>(value).c_str());
    }
    OGRPolygon polygon;
    for (const PlanRing& ring : source.rings) {
      OGRLinearRing linear;
      for (const auto& p : ring) linear.addPoint(p[0], p[1]);
      linear.closeRings();
      polygon.addRing(&linear);
    }
    feature.SetGeometry(&polygon);
    if (layer->CreateFeature(&feature) != OGRERR_NONE) throw Error(what + " '" + path.string() + "': cannot write a feature");
  }
  out.reset();
  memory.publish(path, what);
}

namespace {

/// The 4-connected regions of the cells at or above `threshold` (GDAL's polygonize joins cells
/// the same way): each cell's region number, 0 outside, 1.. in row-major order of their first
/// cell; with each region's cells, sum of values and largest value.
struct Regions {
  std::vector<std::int32_t> label;
  std::vector<std::size_t> cells;  ///< [region - 1]
  std::vector<double> sum, largest;
};

Regions label_regions(const GridGeometry& grid, const std::vector<double>& values, double threshold) {
  Regions regions;
  regions.label.assign(values.size(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t seed = 0; seed < values.size(); ++seed) {
    if (!(values[seed] >= threshold) || regions.label[seed] != 0) continue;
    const auto region = static_cast<std::int32_t>(regions.cells.size() + 1);
    regions.cells.push_back(0);
    regions.sum.push_back(0.0);
    regions.largest.push_back(values[seed]);
    regions.label[seed] = region;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const std::size_t k = stack.back();
      stack.pop_back();
      ++regions.cells.back();
      regions.sum.back() += values[k];
      regions.largest.back() = std::max(regions.largest.back(), values[k]);
      const int column = static_cast<int>(k % static_cast<std::size_t>(grid.columns)), row = static_cast<int>(k / static_cast<std::size_t>(grid.columns));
      const std::array<std::array<int, 2>, 4> neighbours{{{column - 1, row}, {column + 1, row}, {column, row - 1}, {column, row + 1}}};
      for (const auto& [c, r] : neighbours) {
        if (c < 0 || r < 0 || c >= grid.columns || r >= grid.rows) continue;
        const std::size_t n = grid.index(c, r);
        if (values[n] >= threshold && regions.label[n] == 0) {
          regions.label[n] = region;
          stack.push_back(n);
        }
      }
    }
  }
  return regions;
}

}  // namespace

std::size_t write_threshold_outline(const std::filesystem::path& path, const char* driver_name, const GridGeometry& grid,
                                    const std::string& crs_wkt, const std::vector<double>& values, double threshold, std::string* union_wkt) {
  initialise_gdal();
  OGRSpatialReference srs;
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  if (srs.SetFromUserInput(crs_wkt.c_str()) != OGRERR_NONE) throw InputDataError("post: the particles' CRS is not valid WKT");
  Regions regions = label_regions(grid, values, threshold);
  std::vector<std::uint8_t> inside(values.size());
  for (std::size_t k = 0; k < inside.size(); ++k) inside[k] = regions.label[k] != 0 ? 1 : 0;
  const DatasetPtr labels = memory_raster(grid, GDT_Int32, regions.label.data(), "outline"),
                   mask = memory_raster(grid, GDT_Byte, inside.data(), "outline");
  DatasetPtr polygons(GetGDALDriverManager()->GetDriverByName("Memory")->Create("", 0, 0, 0, GDT_Unknown, nullptr));
  OGRLayer* found = polygons->CreateLayer("regions", &srs, wkbPolygon, nullptr);
  OGRFieldDefn region_field("region", OFTInteger);
  found->CreateField(&region_field);
  if (GDALPolygonize(labels->GetRasterBand(1), mask->GetRasterBand(1), OGRLayer::ToHandle(found), 0, nullptr, nullptr, nullptr) != CE_None)
    throw Error("post: polygonize failed for '" + path.string() + "'");
  if (union_wkt != nullptr) {
    OGRMultiPolygon parts;
    found->ResetReading();
    while (OGRFeature* feature = found->GetNextFeature()) {
      if (const OGRGeometry* g = feature->GetGeometryRef(); g != nullptr) parts.addGeometry(g);
      OGRFeature::DestroyFeature(feature);
    }
    const GeometryPtr merged = own(parts.UnionCascaded());
    if (!merged) throw Error("post: cannot merge the outline polygons");
    *union_wkt = to_wkt(*merged);
  }
  const std::size_t count = regions.cells.size();
  if (std::string(driver_name) == "Memory") return count;  // the union alone was wanted
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driver_name);
  if (driver == nullptr) throw Error(std::string("post: GDAL has no ") + driver_name + " driver");
  // Written in memory and published with one checked write.
  MemoryFile staged_in_memory(std::string(".") + driver_name);
  DatasetPtr out(driver->Create(staged_in_memory.name().c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (!out) throw Error("post: cannot create '" + path.string() + "'");
  OGRLayer* layer = out->CreateLayer("deposit", &srs, wkbPolygon, layer_options(driver_name).List());
  if (layer == nullptr) throw Error("post: cannot create the outline layer in '" + path.string() + "'");
  // Each polygon with what a GIS table wants of it: its region's number, the threshold drawn,
  // its area and the volume and largest thickness of its cells.
  for (const auto& [name, type] : std::vector<std::pair<const char*, OGRFieldType>>{
           {"region", OFTInteger}, {"threshold_m", OFTReal}, {"area_m2", OFTReal}, {"volume_m3", OFTReal}, {"max_thickness_m", OFTReal}}) {
    OGRFieldDefn field(name, type);
    if (layer->CreateField(&field) != OGRERR_NONE) throw Error("post: cannot create the field " + std::string(name) + " in '" + path.string() + "'");
  }
  const double cell_area = grid.cell_width * grid.cell_height;
  found->ResetReading();
  while (OGRFeature* polygon = found->GetNextFeature()) {
    const int region = polygon->GetFieldAsInteger(0);
    const auto r = static_cast<std::size_t>(region - 1);
    OGRFeature feature(layer->GetLayerDefn());
    feature.SetField("region", region);
    feature.SetField("threshold_m", threshold);
    feature.SetField("area_m2", static_cast<double>(regions.cells[r]) * cell_area);
    feature.SetField("volume_m3", regions.sum[r] * cell_area);
    feature.SetField("max_thickness_m", regions.largest[r]);
    feature.SetGeometry(polygon->GetGeometryRef());
    OGRFeature::DestroyFeature(polygon);
    if (layer->CreateFeature(&feature) != OGRERR_NONE) throw Error("post: cannot write an outline polygon to '" + path.string() + "'");
  }
  out.reset();
  staged_in_memory.publish(path, "outline");
  return count;
}

std::vector<PlanRing> mask_rings(const GridGeometry& grid, const std::vector<std::uint8_t>& mask) {
  std::vector<std::uint8_t> cells(mask.size());
  for (std::size_t k = 0; k < mask.size(); ++k) cells[k] = mask[k] != 0 ? 1 : 0;
  const DatasetPtr raster = memory_raster(grid, GDT_Byte, cells.data(), "terrain: the domain mask");
  GDALRasterBand* band = raster->GetRasterBand(1);
  DatasetPtr layers(GetGDALDriverManager()->GetDriverByName("Memory")->Create("", 0, 0, 0, GDT_Unknown, nullptr));
  OGRLayer* layer = layers->CreateLayer("domain", nullptr, wkbPolygon, nullptr);
  OGRFieldDefn field("inside", OFTInteger);
  layer->CreateField(&field);
  // The band is its own mask: only the cells of 1 become polygons.
  if (GDALPolygonize(band, band, OGRLayer::ToHandle(layer), 0, nullptr, nullptr, nullptr) != CE_None)
    throw Error("terrain: polygonize of the domain mask failed");
  std::vector<PlanRing> rings;
  layer->ResetReading();
  while (OGRFeature* feature = layer->GetNextFeature()) {
    if (const OGRGeometry* g = feature->GetGeometryRef(); g != nullptr)
      for (PlanRing& ring : rings_of_polygon_wkt(to_wkt(*g))) {
        // A staircase along cell edges: keep the corners, drop the points inside a straight run.
        if (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();
        PlanRing corners;
        const std::size_t n = ring.size();
        for (std::size_t k = 0; k < n; ++k) {
          const auto& before = ring[(k + n - 1) % n];
          const auto& at = ring[k];
          const auto& after = ring[(k + 1) % n];
          const double cross = (at[0] - before[0]) * (after[1] - at[1]) - (at[1] - before[1]) * (after[0] - at[0]);
          if (std::abs(cross) > 1e-9 * grid.cell_width * grid.cell_height) corners.push_back(at);
        }
        if (corners.size() >= 3) rings.push_back(std::move(corners));
      }
    OGRFeature::DestroyFeature(feature);
  }
  return rings;
}

std::vector<PlanRing> read_polygon_rings(const std::filesystem::path& path, const std::string& role, const std::string& crs_wkt,
                                         const std::string& assign_crs_wkt) {
  VectorReadOptions options;
  options.target_crs_wkt = crs_wkt;
  options.assign_crs_wkt = assign_crs_wkt;
  const io::VectorData data = read_vector(path, role, options);
  std::vector<PlanRing> rings;
  for (const auto& feature : data.features) {
    const bool closed_lines = feature.kind == GeometryKind::line &&
                              std::all_of(feature.parts.begin(), feature.parts.end(), [](const auto& part) {
                                return part.size() >= 4 && part.front()[0] == part.back()[0] && part.front()[1] == part.back()[1];
                              });
    if (feature.kind != GeometryKind::polygon && !closed_lines)
      throw InputDataError(role + " '" + path.string() + "': feature " + std::to_string(feature.feature_id) +
                           " is neither a polygon nor a closed line");
    for (const auto& part : feature.parts) {
      PlanRing ring;
      for (const auto& point : part) ring.push_back({point[0], point[1]});
      rings.push_back(std::move(ring));
    }
  }
  return rings;
}

}  // namespace runout::io
