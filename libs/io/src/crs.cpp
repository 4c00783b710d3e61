#include "runout/io/crs.hpp"

#include <ogr_spatialref.h>

#include <cmath>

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
