#include "runout/io/crs.hpp"

#include <ogr_spatialref.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "runout/core/error.hpp"

namespace runout::io {

namespace {
OGRSpatialReference spatial_reference(const std::string& wkt) {
  OGRSpatialReference reference;
  if (wkt.empty() || reference.importFromWkt(wkt.c_str()) != OGRERR_NONE)
    throw InputDataError("crs: text is not a coordinate reference system");
  reference.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return reference;
}

std::string to_wkt2(const OGRSpatialReference& reference) {
  char* text = nullptr;
  const char* const options[] = {"FORMAT=WKT2_2019", nullptr};
  reference.exportToWkt(&text, options);
  std::string wkt = text != nullptr ? text : "";
  CPLFree(text);
  return wkt;
}
}  // namespace

CrsInfo describe_crs(const std::string& wkt) {
  OGRSpatialReference reference = spatial_reference(wkt);
  CrsInfo info;
  info.name = reference.GetName() != nullptr ? reference.GetName() : "unnamed";
  info.geographic = reference.IsGeographic() != 0;
  info.projected = reference.IsProjected() != 0;
  if (info.projected) {
    const char* unit_name = nullptr;
    info.linear_unit_m = reference.GetLinearUnits(&unit_name);
    info.linear_unit_name = unit_name != nullptr ? unit_name : "";
  }
  const char* authority = reference.GetAuthorityName(nullptr);
  const char* code = reference.GetAuthorityCode(nullptr);
  if (authority != nullptr && code != nullptr && std::string(authority) == "EPSG") info.epsg = std::atoi(code);
  return info;
}

std::string crs_wkt_from_epsg(int epsg) {
  OGRSpatialReference reference;
  if (reference.importFromEPSG(epsg) != OGRERR_NONE)
    throw ConfigError("crs: EPSG:" + std::to_string(epsg) + " is not a CRS GDAL knows");
  return to_wkt2(reference);
}

std::string crs_wkt_from_user_input(const std::string& text, const std::string& where) {
  OGRSpatialReference reference;
  if (text.empty() || reference.SetFromUserInput(text.c_str()) != OGRERR_NONE || reference.IsEmpty())
    throw ConfigError(where + ": '" + text + "' is not a coordinate reference system GDAL knows (EPSG:code, WKT or PROJ)");
  return to_wkt2(reference);
}

std::string outside_area_of_use(const std::string& wkt, const std::vector<std::array<double, 2>>& points) {
  const OGRSpatialReference reference = spatial_reference(wkt);
  double west = 0, south = 0, east = 0, north = 0;
  const char* area_name = nullptr;
  if (!reference.GetAreaOfUse(&west, &south, &east, &north, &area_name) || west == -1000.0) return "";
  OGRSpatialReference geographic;
  geographic.SetWellKnownGeogCS("WGS84");
  geographic.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  const std::unique_ptr<OGRCoordinateTransformation> to_degrees(OGRCreateCoordinateTransformation(&reference, &geographic));
  if (!to_degrees) return "";
  // An area of use may cross the antimeridian (west > east).
  const auto inside_longitude = [&](double lon) { return west <= east ? lon >= west && lon <= east : lon >= west || lon <= east; };
  std::size_t outside = 0;
  std::array<double, 2> first{};
  std::array<double, 2> first_degrees{};
  for (const auto& point : points) {
    double x = point[0], y = point[1];
    const bool transformed = to_degrees->Transform(1, &x, &y) != 0 && std::isfinite(x) && std::isfinite(y);
    if (transformed && inside_longitude(x) && y >= south && y <= north) continue;
    if (outside++ == 0) {
      first = point;
      first_degrees = transformed ? std::array<double, 2>{x, y} : std::array<double, 2>{NAN, NAN};
    }
  }
  if (outside == 0) return "";
  char text[400];
  std::snprintf(text, sizeof text,
                "%zu of %zu corner points lie outside the area of use of '%s' (%s: longitude %.6g to %.6g, latitude %.6g to %.6g); "
                "e.g. (%.10g, %.10g), at longitude %.6g, latitude %.6g: are these the CRS's coordinates?",
                outside, points.size(), reference.GetName() != nullptr ? reference.GetName() : "unnamed", area_name != nullptr ? area_name : "",
                west, east, south, north, first[0], first[1], first_degrees[0], first_degrees[1]);
  return text;
}

int utm_epsg_for(double longitude_deg, double latitude_deg) {
  const double wrapped = longitude_deg - 360.0 * std::floor((longitude_deg + 180.0) / 360.0);
  const int zone = std::min(60, static_cast<int>(std::floor((wrapped + 180.0) / 6.0)) + 1);
  return (latitude_deg >= 0 ? 32600 : 32700) + zone;
}

bool same_crs(const std::string& wkt_a, const std::string& wkt_b) {
  const OGRSpatialReference a = spatial_reference(wkt_a);
  const OGRSpatialReference b = spatial_reference(wkt_b);
  const char* const options[] = {"IGNORE_DATA_AXIS_TO_SRS_AXIS_MAPPING=YES", "CRITERION=EQUIVALENT", nullptr};
  return a.IsSame(&b, options) != 0;
}

struct CoordinateTransform::Impl {
  OGRSpatialReference from;
  OGRSpatialReference to;
  std::unique_ptr<OGRCoordinateTransformation> transform;
};

CoordinateTransform::CoordinateTransform(const std::string& from_wkt, const std::string& to_wkt)
    : impl_(std::make_unique<Impl>()) {
  impl_->from = spatial_reference(from_wkt);
  impl_->to = spatial_reference(to_wkt);
  impl_->transform.reset(OGRCreateCoordinateTransformation(&impl_->from, &impl_->to));
  if (!impl_->transform)
    throw InputDataError("crs: no transformation from '" + std::string(impl_->from.GetName()) + "' to '" +
                         impl_->to.GetName() + "'");
}

CoordinateTransform::~CoordinateTransform() = default;
CoordinateTransform::CoordinateTransform(CoordinateTransform&&) noexcept = default;
CoordinateTransform& CoordinateTransform::operator=(CoordinateTransform&&) noexcept = default;

void CoordinateTransform::apply(std::vector<std::array<double, 3>>& points) const {
  for (auto& point : points) {
    double x = point[0], y = point[1];
    if (!impl_->transform->Transform(1, &x, &y) || !std::isfinite(x) || !std::isfinite(y))
      throw InputDataError("crs: point (" + std::to_string(point[0]) + ", " + std::to_string(point[1]) +
                           ") cannot be transformed to '" + impl_->to.GetName() + "'");
    point[0] = x;
    point[1] = y;
  }
}

std::array<double, 2> CoordinateTransform::apply(double x, double y) const {
  std::vector<std::array<double, 3>> one{{x, y, 0.0}};
  apply(one);
  return {one[0][0], one[0][1]};
}

}  // namespace runout::io
