#pragma once
/// \file
/// Pictures of a run, drawn with Cairo into PNG files: the deposit map (hillshaded terrain,
/// thickness colours with their legend, outlines, scale bar, north arrow) and line plots (the
/// kinetic energy history, a sweep's L_M against its parameter). Coordinates are the run's
/// projected CRS in metres; north is up (grid north of that CRS).

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "runout/io/polygons.hpp"
#include "runout/io/relief.hpp"
#include "runout/core/triangle_mesh.hpp"
#include "runout/io/raster.hpp"

namespace runout::post {

/// A closed ring of plan points [m]; the last point need not repeat the first
/// (io::rings_of_polygon_wkt gives them from an outline's WKT).
using Ring = io::PlanRing;

/// What the deposit map shows.
struct DepositMap {
  std::string title;
  std::string crs_name;  ///< printed under the map ("WGS 84 / UTM zone 49N")
  /// Terrain elevation [m] for the hillshade, NaN off the terrain; it also sets the map's extent.
  io::GridGeometry terrain_grid;
  std::vector<double> elevation;
  /// Deposit thickness [m] on its own grid; cells below `threshold_m` are left clear.
  io::GridGeometry thickness_grid;
  std::vector<double> thickness;
  double threshold_m = 0.5;
  std::vector<Ring> simulated_outline;  ///< solid black
  std::vector<Ring> surveyed_outline;   ///< dashed red; "surveyed_label" names it in the legend
  std::string surveyed_label = "surveyed deposit";
  std::vector<Ring> source_outline;     ///< dotted blue: where the mass started
  std::vector<Ring> reference_outline;  ///< dash-dotted orange: a reference raster's footprint
  std::string reference_label = "reference";
  std::string thickness_label = "deposit thickness [m]";  ///< the colour bar's title
  std::string outline_label = "simulated deposit";        ///< the legend's name of the solid outline
  std::string clear_note;  ///< under the colour bar; default "clear below <threshold_m> m"
  int contour_lines = 12;               ///< about this many elevation contours (0: none), each labelled
  /// A classed map instead of a thickness map (hazard intensity): a cell of value k = 1, 2, ...
  /// is drawn in classes[k - 1]'s colour and named in the legend, 0 left clear; empty: the
  /// thickness with its colour bar. A class with an empty label is left out of the legend.
  struct MapClass {
    std::string label;
    double r = 0, g = 0, b = 0;
  };
  std::vector<MapClass> classes;
};

/// The outline of the cells of `values` at or above `threshold` (GDAL's polygonize, in memory),
/// as rings to draw.
std::vector<Ring> threshold_rings(const io::GridGeometry& grid, const std::string& crs_wkt, const std::vector<double>& values,
                                  double threshold);

/// Frames `map` over its terrain: terrain_grid covers the thickness grid and the surveyed
/// outline with an 8% margin, on cells of about 1/900 of the width (no finer than half a
/// thickness cell), and `elevation` samples `terrain` there (NaN everywhere without one).
void frame_map_over_terrain(DepositMap& map, const TriangleMesh* terrain);

/// Writes `map` as a PNG about `width_px` wide (the height follows the map's aspect); returns
/// the elevation contours drawn (GDAL's contour generator at contour_levels), for a GIS layer.
/// \throws Error if Cairo cannot write the file; std::invalid_argument for inconsistent sizes.
std::vector<io::ContourLine> write_deposit_map_png(const std::filesystem::path& path, const DepositMap& map, int width_px = 1400);

/// One curve of a line plot.
struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  ///< same length; non-finite points break the line
  bool markers = false;      ///< draw a dot at every point (sweeps); otherwise a line only
  bool line = true;
};

/// A labelled point drawn over a plot (e.g. the peak of a curve).
struct PlotNote {
  double x = 0, y = 0;
  std::string text;
};

struct LinePlot {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  std::vector<PlotNote> notes;
  bool y_from_zero = true;  ///< include 0 on the y axis (energies, lengths)
  bool log_y = false;       ///< logarithmic y axis with ticks at powers of ten (non-positive y are left out)
};

/// Writes `plot` as a PNG of `width_px` x `height_px`.
/// \throws Error if Cairo cannot write the file; std::invalid_argument if no series has a finite point.
void write_line_plot_png(const std::filesystem::path& path, const LinePlot& plot, int width_px = 1000, int height_px = 620);

/// Tick positions between `low` and `high`: about `count` of them at 1, 2 or 5 x 10^k steps.
std::vector<double> nice_ticks(double low, double high, int count);

/// The contour levels a map of `elevation` [m] draws (NaN ignored): about `lines` nice levels
/// over its range; none for lines <= 0 or a flat or empty grid.
std::vector<double> contour_levels(const std::vector<double>& elevation, int lines);

}  // namespace runout::post
