#pragma once
/// \file
/// The synthetic Shenzhen-like site (docs/shenzhen_site.md): a former quarry pit open to the
/// north with a bedrock lip 17 m above its floor, a slope of at most 22 deg below the lip onto
/// a plain, and a landfill whose top falls from 160 m in the south to 46 m at its north edge
/// (Liang et al. 2017, "Geological conditions"). No public DEM of the site exists; every
/// shape not published is an assumption listed in that document with its reason.
///
/// Coordinates are the site's local frame [m]: x east, y grid north, origin at the centre of
/// the lip crest, which lies at UTM 49N (EPSG:32649) easting 801020, northing 2513280.

#include <array>
#include <vector>

namespace runout::site {

/// Where the local frame sits in EPSG:32649 [m] and the extent the rasters cover.
struct SiteFrame {
  static constexpr int epsg = 32649;
  static constexpr double easting = 801020.0, northing = 2513280.0;
  static constexpr double west = -1000.0, east = 1000.0, south = -900.0, north = 1600.0;
};

/// g_p, the plain's fall to the north [-] (an assumption, docs/shenzhen_site.md section 5).
inline constexpr double kDefaultPlainFall = 0.005;

/// Elevation [m] of the ground before filling: the pit floor, its walls, the lip, the slope
/// below it and the plain falling `plain_fall` to the north (docs/shenzhen_site.md section 5).
double bedrock_elevation(double x, double y, double plain_fall = kDefaultPlainFall);
/// The centreline profile Zc(y) [m] of the valley floor (x = 0).
double centreline_elevation(double y, double plain_fall = kDefaultPlainFall);
/// The landfill's top [m] at northing y: planar at 40 % from 46 m up to a flat top at 160 m,
/// or in `terraces` equal benches (0 = planar) (section 6).
double landfill_top(double y, int terraces = 0);
/// The northing [m] of the landfill's north edge, where the slope below the lip is at 46 m.
double landfill_toe_y();
/// Fill thickness [m]: max(0, top - bedrock) south of the toe, 0 north of it.
double fill_thickness(double x, double y, int terraces = 0);

/// The reconstructed deposit outline (section 8, NOT a survey): 56 vertices, counter-clockwise,
/// mirror-symmetric about x = 0, from the crown at (0, -160) to the toe at (0, 940).
std::vector<std::array<double, 2>> reconstructed_deposit_outline();

}  // namespace runout::site
