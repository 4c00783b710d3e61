#pragma once
/// \file
/// Coordinate reference systems, through GDAL/OGR: what a CRS is, which UTM zone a place
/// lies in, and transforming coordinates between CRSs. Axis order is always x = east
/// (longitude), y = north (latitude), whatever the CRS's official axis order.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace runout::io {

/// What the project needs to know about a CRS.
struct CrsInfo {
  std::string name;             ///< e.g. "WGS 84 / UTM zone 32N"
  bool geographic = false;      ///< coordinates in degrees
  bool projected = false;       ///< coordinates in a linear unit
  double linear_unit_m = 1.0;   ///< metres per horizontal unit (projected CRSs)
  std::string linear_unit_name; ///< e.g. "metre", "US survey foot"
  std::optional<int> epsg;      ///< EPSG code when the CRS is identified as one
};

/// Describes a WKT CRS. \throws InputDataError if the text is not a CRS.
CrsInfo describe_crs(const std::string& wkt);

/// WKT2 of an EPSG code. \throws ConfigError if GDAL does not know the code.
std::string crs_wkt_from_epsg(int epsg);

/// WKT2 of a CRS as a user writes it: "EPSG:32632", a PROJ string, WKT, or anything else
/// gdal_translate's -a_srs takes. \throws ConfigError naming `where` if GDAL cannot read it.
std::string crs_wkt_from_user_input(const std::string& text, const std::string& where);

/// Where the points (x, y in `wkt`'s CRS) lie outside the CRS's area of use: a sentence that
/// says how far, for a warning (UTM eastings of a local grid, say), or empty when they lie
/// inside, or the CRS states no area of use.
std::string outside_area_of_use(const std::string& wkt, const std::vector<std::array<double, 2>>& points);

/// EPSG code of the WGS 84 UTM zone containing a longitude/latitude [deg]
/// (326zz north, 327zz south; the Norway and Svalbard exceptions are not applied).
int utm_epsg_for(double longitude_deg, double latitude_deg);

/// True when the two WKTs describe the same CRS (ignoring axis-order metadata).
bool same_crs(const std::string& wkt_a, const std::string& wkt_b);

/// Transforms points between two CRSs (x east, y north, z unchanged).
class CoordinateTransform {
 public:
  /// \throws InputDataError if no transformation exists between the two CRSs.
  CoordinateTransform(const std::string& from_wkt, const std::string& to_wkt);
  ~CoordinateTransform();
  CoordinateTransform(CoordinateTransform&&) noexcept;
  CoordinateTransform& operator=(CoordinateTransform&&) noexcept;

  /// Transforms in place. \throws InputDataError if a point cannot be transformed.
  void apply(std::vector<std::array<double, 3>>& points) const;
  /// Transforms one (x, y).
  std::array<double, 2> apply(double x, double y) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace runout::io
