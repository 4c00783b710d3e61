#include "runout/post/figure.hpp"
#include "runout/post/deposit.hpp"
#include "runout/io/polygons.hpp"
#include "runout/io/relief.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "runout/core/error.hpp"
#include "runout/core/files.hpp"

namespace runout::post {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
const char* const font_family = "DejaVu Sans";  // installed by setup.sh (fonts-dejavu-core)

struct SurfaceCloser {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextCloser {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceCloser>;
using ContextPtr = std::unique_ptr<cairo_t, ContextCloser>;

struct Colour {
  double r, g, b;
};

/// The viridis colour map (perceptually uniform, legible in grey and to colour-blind readers)
/// through its published anchor colours at 0, 1/8, ..., 1.
Colour viridis(double t) {
  static constexpr std::array<Colour, 9> anchors{{{0.267, 0.005, 0.329},
                                                  {0.283, 0.141, 0.458},
                                                  {0.254, 0.265, 0.530},
                                                  {0.207, 0.372, 0.553},
                                                  {0.164, 0.471, 0.558},
                                                  {0.128, 0.567, 0.551},
                                                  {0.135, 0.659, 0.518},
                                                  {0.478, 0.821, 0.318},
                                                  {0.993, 0.906, 0.144}}};
  t = std::clamp(t, 0.0, 1.0) * (anchors.size() - 1);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(t), anchors.size() - 2);
  const double f = t - k;
  return {anchors[k].r + f * (anchors[k + 1].r - anchors[k].r), anchors[k].g + f * (anchors[k + 1].g - anchors[k].g),
          anchors[k].b + f * (anchors[k + 1].b - anchors[k].b)};
}

/// A categorical palette for line plots (distinct in hue and lightness).
Colour series_colour(std::size_t k) {
  static constexpr std::array<Colour, 6> palette{
      {{0.00, 0.45, 0.70}, {0.84, 0.37, 0.00}, {0.00, 0.62, 0.45}, {0.80, 0.47, 0.65}, {0.34, 0.34, 0.34}, {0.90, 0.62, 0.00}}};
  return palette[k % palette.size()];
}

std::uint32_t pack(Colour c, double alpha) {
  const auto byte = [](double v) { return static_cast<std::uint32_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); };
  // Cairo's ARGB32 is premultiplied.
  return byte(alpha) << 24 | byte(c.r * alpha) << 16 | byte(c.g * alpha) << 8 | byte(c.b * alpha);
}

void check_status(cairo_t* cr, const std::filesystem::path& path) {
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
    throw Error("figure '" + path.string() + "': cairo: " + cairo_status_to_string(cairo_status(cr)));
}

void write_png(cairo_surface_t* surface, const std::filesystem::path& path) {
  cairo_surface_flush(surface);
  // Encoded in memory, then one checked write (cairo's file path reports only "write error").
  std::string bytes;
  const auto append = [](void* closure, const unsigned char* data, unsigned int length) {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
    return CAIRO_STATUS_SUCCESS;
  };
  if (const cairo_status_t status = cairo_surface_write_to_png_stream(surface, append, &bytes); status != CAIRO_STATUS_SUCCESS)
    throw Error("figure '" + path.string() + "': cannot encode it: " + cairo_status_to_string(status));
  core::write_file(path, bytes, "figure");
}

enum class Align { left, centre, right };

void text(cairo_t* cr, double x, double y, const std::string& s, double size, Align align = Align::left, bool bold = false,
          double angle = 0.0) {
  cairo_select_font_face(cr, font_family, CAIRO_FONT_SLANT_NORMAL, bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t extents;
  cairo_text_extents(cr, s.c_str(), &extents);
  const double shift = align == Align::left ? 0.0 : align == Align::centre ? -0.5 * extents.x_advance : -extents.x_advance;
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, angle);
  cairo_move_to(cr, shift, 0.0);
  cairo_show_text(cr, s.c_str());
  cairo_restore(cr);
}

/// Labels for ticks: a common power of ten factored out of very large or small values.
struct TickLabels {
  std::vector<std::string> labels;
  std::string factor;  ///< "" or " [x 1e12]"
};

TickLabels tick_labels(const std::vector<double>& ticks) {
  TickLabels out;
  double largest = 0.0, step = ticks.size() > 1 ? std::abs(ticks[1] - ticks[0]) : 1.0;
  for (const double t : ticks) largest = std::max(largest, std::abs(t));
  double scale = 1.0;
  if (largest > 0) {
    const int exponent = static_cast<int>(std::floor(std::log10(largest)));
    // Eastings and northings (up to 1e7 m) stay whole numbers; energies of 1e12 J do not.
    if (exponent >= 8 || exponent <= -4) {
      scale = std::pow(10.0, exponent);
      out.factor = " [x 1e" + std::to_string(exponent) + "]";
    }
  }
  step /= scale;
  const int decimals = step > 0 ? std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9))) : 0;
  for (const double t : ticks) {
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, t / scale + 0.0);
    out.labels.emplace_back(buffer);
  }
  return out;
}

/// A plan point of the map in pixels.
struct MapFrame {
  double left, top, scale, west, north;  // px, px, px per m, m, m
  double x(double easting) const { return left + (easting - west) * scale; }
  double y(double northing) const { return top + (north - northing) * scale; }
};

/// Paints `values` over `grid` (colour per cell from `colour_of`, which returns alpha 0 for none).
template <typename TColour>
void paint_grid(cairo_t* cr, const MapFrame& frame, const io::GridGeometry& grid, const std::vector<double>& values, TColour&& colour_of,
                cairo_filter_t filter) {
  SurfacePtr image(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, grid.columns, grid.rows));
  unsigned char* data = cairo_image_surface_get_data(image.get());
  const int stride = cairo_image_surface_get_stride(image.get());
  for (int row = 0; row < grid.rows; ++row) {
    auto* line = reinterpret_cast<std::uint32_t*>(data + static_cast<std::ptrdiff_t>(row) * stride);
    for (int column = 0; column < grid.columns; ++column) line[column] = colour_of(values[grid.index(column, row)]);
  }
  cairo_surface_mark_dirty(image.get());
  cairo_save(cr);
  cairo_translate(cr, frame.x(grid.origin_x), frame.y(grid.origin_y));
  cairo_scale(cr, frame.scale * grid.cell_width, frame.scale * grid.cell_height);
  cairo_set_source_surface(cr, image.get(), 0.0, 0.0);
  cairo_pattern_set_filter(cairo_get_source(cr), filter);
  cairo_paint(cr);
  cairo_restore(cr);
}

void trace_rings(cairo_t* cr, const MapFrame& frame, const std::vector<Ring>& rings) {
  for (const Ring& ring : rings) {
    if (ring.size() < 3) continue;
    cairo_move_to(cr, frame.x(ring[0][0]), frame.y(ring[0][1]));
    for (std::size_t k = 1; k < ring.size(); ++k) cairo_line_to(cr, frame.x(ring[k][0]), frame.y(ring[k][1]));
    cairo_close_path(cr);
  }
}

struct LineStyle {
  Colour colour;
  double width;
  std::vector<double> dashes;
};
const LineStyle simulated_style{{0.0, 0.0, 0.0}, 2.2, {}};
const LineStyle surveyed_style{{0.85, 0.10, 0.10}, 2.4, {9.0, 5.0}};
const LineStyle source_style{{0.10, 0.35, 0.90}, 2.0, {2.5, 3.5}};
const LineStyle reference_style{{0.95, 0.55, 0.05}, 2.2, {10.0, 3.5, 2.5, 3.5}};

void use(cairo_t* cr, const LineStyle& style) {
  cairo_set_source_rgb(cr, style.colour.r, style.colour.g, style.colour.b);
  cairo_set_line_width(cr, style.width);
  cairo_set_dash(cr, style.dashes.data(), static_cast<int>(style.dashes.size()), 0.0);
}

/// A length for a scale bar: 1, 2 or 5 x 10^k m, close to `about`.
double round_length(double about) {
  const double power = std::pow(10.0, std::floor(std::log10(about)));
  for (const double m : {5.0, 2.0, 1.0})
    if (m * power <= about) return m * power;
  return power;
}

std::string length_label(double metres) {
  char buffer[32];
  if (metres >= 1000.0)
    std::snprintf(buffer, sizeof buffer, "%g km", metres / 1000.0);
  else
    std::snprintf(buffer, sizeof buffer, "%g m", metres);
  return buffer;
}

}  // namespace

std::vector<double> nice_ticks(double low, double high, int count) {
  if (!(high > low) || count < 1) return {low};
  const double rough = (high - low) / count;
  const double power = std::pow(10.0, std::floor(std::log10(rough)));
  // The step of 1, 2, 5 or 10 x 10^k whose tick count comes closest to `count`.
  double step = power;
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (std::abs((high - low) / (m * power) - count) < std::abs((high - low) / step - count)) step = m * power;
  std::vector<double> ticks;
  for (double t = std::ceil(low / step - 1e-9) * step; t <= high + 1e-9 * step; t += step) ticks.push_back(std::abs(t) < 1e-12 * step ? 0.0 : t);
  return ticks;
}

std::vector<double> contour_levels(const std::vector<double>& elevation, int lines) {
  if (lines <= 0) return {};
  double low = INFINITY, high = -INFINITY;
  for (const double z : elevation)
    if (std::isfinite(z)) {
      low = std::min(low, z);
      high = std::max(high, z);
    }
  return std::isfinite(low) && high > low ? nice_ticks(low, high, lines) : std::vector<double>{};
}

namespace {

/// The map's layout in pixels: the frame's corner and size.
struct MapLayout {
  double left = 100, right = 230, top = 64, bottom = 96;
  double map_width = 0, map_height = 0;
};

/// Labels each contour level with its elevation where a piece of it (`pieces`: level index,
/// map-pixel midpoint) lies at least kLabelSpacing pixels from every label placed so far, at
/// most three a level, on a pale box so the hillshade does not swallow it.
void label_contours(cairo_t* cr, const std::vector<double>& levels, const std::vector<std::pair<std::size_t, std::array<double, 2>>>& pieces) {
  constexpr double kLabelSpacing = 170.0;  // [px]
  constexpr int kLabelsPerLevel = 3;
  const TickLabels names = tick_labels(levels);
  std::vector<std::array<double, 2>> placed;
  std::vector<int> per_level(levels.size(), 0);
  // Every 37th piece first, so labels spread over the map instead of gathering where the scan starts.
  for (std::size_t start = 0; start < 37; ++start)
    for (std::size_t k = start; k < pieces.size(); k += 37) {
      const auto& [level, at] = pieces[k];
      if (per_level[level] >= kLabelsPerLevel) continue;
      const bool clear = std::all_of(placed.begin(), placed.end(), [&](const auto& p) { return std::hypot(p[0] - at[0], p[1] - at[1]) > kLabelSpacing; });
      if (!clear) continue;
      placed.push_back(at);
      ++per_level[level];
      cairo_select_font_face(cr, font_family, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
      cairo_set_font_size(cr, 10);
      cairo_text_extents_t extents;
      cairo_text_extents(cr, names.labels[level].c_str(), &extents);
      cairo_set_source_rgba(cr, 1.0, 1.0, 0.96, 0.75);
      cairo_rectangle(cr, at[0] - 0.5 * extents.x_advance - 2, at[1] - 7, extents.x_advance + 4, 13);
      cairo_fill(cr);
      cairo_set_source_rgb(cr, 0.3, 0.22, 0.1);
      text(cr, at[0], at[1] + 3.5, names.labels[level], 10, Align::centre);
    }
}

/// The elevation contours `contours` at `levels`, labelled with their elevations; returns the
/// contour interval [m] (0 for none).
double draw_contours(cairo_t* cr, const MapFrame& frame, const std::vector<double>& levels, const std::vector<io::ContourLine>& contours) {
  if (levels.empty()) return 0.0;
  std::vector<std::pair<std::size_t, std::array<double, 2>>> pieces;  // level index, a segment's midpoint [px]
  cairo_set_source_rgba(cr, 0.25, 0.2, 0.1, 0.45);
  cairo_set_line_width(cr, 0.8);
  for (const io::ContourLine& line : contours) {
    const auto level = static_cast<std::size_t>(std::min_element(levels.begin(), levels.end(), [&](double a, double b) {
                                                  return std::abs(a - line.level) < std::abs(b - line.level);
                                                }) - levels.begin());
    cairo_move_to(cr, frame.x(line.points[0][0]), frame.y(line.points[0][1]));
    for (std::size_t k = 1; k < line.points.size(); ++k) {
      cairo_line_to(cr, frame.x(line.points[k][0]), frame.y(line.points[k][1]));
      pieces.push_back({level, {frame.x(0.5 * (line.points[k - 1][0] + line.points[k][0])), frame.y(0.5 * (line.points[k - 1][1] + line.points[k][1]))}});
    }
  }
  cairo_stroke(cr);
  label_contours(cr, levels, pieces);
  return levels.size() > 1 ? levels[1] - levels[0] : 0.0;
}

/// Scale bar (lower left): four alternating segments on a white panel.
void draw_scale_bar(cairo_t* cr, const MapFrame& frame, const MapLayout& layout, double extent_x) {
  const double left = layout.left, top = layout.top, map_height = layout.map_height;
  const double bar_metres = round_length(0.25 * extent_x);
  const double bar_px = bar_metres * frame.scale, bar_x = left + 18, bar_y = top + map_height - 26;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
  cairo_rectangle(cr, bar_x - 10, bar_y - 26, bar_px + 70, 40);
  cairo_fill(cr);
  for (int k = 0; k < 4; ++k) {
    cairo_rectangle(cr, bar_x + k * bar_px / 4, bar_y, bar_px / 4, 7);
    if (k % 2 == 0)
      cairo_set_source_rgb(cr, 0, 0, 0);
    else
      cairo_set_source_rgb(cr, 1, 1, 1);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 1);
    cairo_stroke(cr);
  }
  text(cr, bar_x, bar_y - 6, "0", 13, Align::centre);
  text(cr, bar_x + bar_px, bar_y - 6, length_label(bar_metres), 13, Align::centre);

}

/// North arrow (upper right): grid north of the map's CRS.
void draw_north_arrow(cairo_t* cr, const MapLayout& layout) {
  const double left = layout.left, top = layout.top, map_width = layout.map_width;
  const double arrow_x = left + map_width - 34, arrow_y = top + 22;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.8);
  cairo_new_path(cr);
  cairo_arc(cr, arrow_x, arrow_y + 26, 24, 0, 2 * std::numbers::pi);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_move_to(cr, arrow_x, arrow_y + 6);
  cairo_line_to(cr, arrow_x + 9, arrow_y + 40);
  cairo_line_to(cr, arrow_x, arrow_y + 32);
  cairo_line_to(cr, arrow_x - 9, arrow_y + 40);
  cairo_close_path(cr);
  cairo_fill(cr);
  text(cr, arrow_x, arrow_y + 3, "N", 14, Align::centre, true);
}

/// The frame, its coordinate ticks, the axis names, the title and the CRS.
void draw_frame_and_ticks(cairo_t* cr, const MapFrame& frame, const MapLayout& layout, const DepositMap& map) {
  const double left = layout.left, top = layout.top, map_width = layout.map_width, map_height = layout.map_height;
  const io::GridGeometry& area = map.terrain_grid;
  const double extent_x = area.columns * area.cell_width, extent_y = area.rows * area.cell_height;
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.2);
  cairo_rectangle(cr, left, top, map_width, map_height);
  cairo_stroke(cr);
  const std::vector<double> eastings = nice_ticks(area.origin_x, area.origin_x + extent_x, 5);
  const TickLabels east_labels = tick_labels(eastings);
  for (std::size_t k = 0; k < eastings.size(); ++k) {
    const double x = frame.x(eastings[k]);
    cairo_move_to(cr, x, top + map_height);
    cairo_line_to(cr, x, top + map_height + 6);
    cairo_stroke(cr);
    text(cr, x, top + map_height + 22, east_labels.labels[k], 12, Align::centre);
  }
  const std::vector<double> northings = nice_ticks(area.origin_y - extent_y, area.origin_y, 5);
  const TickLabels north_labels = tick_labels(northings);
  for (std::size_t k = 0; k < northings.size(); ++k) {
    const double y = frame.y(northings[k]);
    cairo_move_to(cr, left - 6, y);
    cairo_line_to(cr, left, y);
    cairo_stroke(cr);
    text(cr, left - 12, y, north_labels.labels[k], 12, Align::centre, false, -std::numbers::pi / 2);
  }
  text(cr, left + map_width / 2, top + map_height + 44, "easting [m]", 13, Align::centre);
  text(cr, 22, top + map_height / 2, "northing [m]", 13, Align::centre, false, -std::numbers::pi / 2);
  text(cr, left, top + map_height + 70, map.crs_name, 12);
  text(cr, left, 36, map.title, 19, Align::left, true);

}

/// The legend of the map's lines from `legend_y` down: the outline, the surveyed, reference and
/// source outlines where drawn, the contours' interval.
void draw_line_legend(cairo_t* cr, double bar_left, double legend_y, const DepositMap& map, double contour_step) {
  const auto legend_line = [&](const LineStyle& style, const std::string& label) {
    use(cr, style);
    cairo_move_to(cr, bar_left, legend_y - 4);
    cairo_line_to(cr, bar_left + 34, legend_y - 4);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, bar_left + 42, legend_y, label, 12);
    legend_y += 24;
  };
  legend_line(simulated_style, map.outline_label);
  if (!map.surveyed_outline.empty()) legend_line(surveyed_style, map.surveyed_label);
  if (!map.reference_outline.empty()) legend_line(reference_style, map.reference_label);
  if (!map.source_outline.empty()) legend_line(source_style, "source (start)");
  if (contour_step > 0) {
    char note[64];
    std::snprintf(note, sizeof note, "contours every %g m", contour_step);
    legend_line({{0.25, 0.2, 0.1}, 0.8, {}}, note);
  }
}

/// The swatches of a classed map, highest class first, then the legend of the lines.
void draw_class_legend(cairo_t* cr, double left, double top, const DepositMap& map, double contour_step) {
  double y = top;
  for (std::size_t k = map.classes.size(); k-- > 0;) {
    const auto& c = map.classes[k];
    if (c.label.empty()) continue;  // a class the map's scheme does not have
    cairo_set_source_rgba(cr, c.r, c.g, c.b, 0.85);
    cairo_rectangle(cr, left, y, 22, 16);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_rectangle(cr, left, y, 22, 16);
    cairo_stroke(cr);
    text(cr, left + 30, y + 13, c.label, 12);
    y += 26;
  }
  if (!map.clear_note.empty()) text(cr, left, y + 10, map.clear_note, 12);
  draw_line_legend(cr, left, y + 54, map, contour_step);
}

/// The thickness colour bar from the threshold to `thickest`, and the legend of the lines.
void draw_colour_bar_and_legend(cairo_t* cr, const MapLayout& layout, const DepositMap& map, double thickest, double contour_step) {
  const double left = layout.left, top = layout.top, map_width = layout.map_width, map_height = layout.map_height;
  const double range = std::max(thickest - map.threshold_m, 1e-9);
  const double bar_left = left + map_width + 30, bar_top = top + 30, bar_height = std::min(300.0, 0.55 * map_height), bar_width = 22;
  text(cr, bar_left, top + 14, map.thickness_label, 13, Align::left, true);
  if (!map.classes.empty()) {
    draw_class_legend(cr, bar_left, bar_top, map, contour_step);
    return;
  }
  for (int k = 0; k < 200; ++k) {
    const Colour c = viridis(1.0 - k / 199.0);
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    cairo_rectangle(cr, bar_left, bar_top + k * bar_height / 200.0, bar_width, bar_height / 200.0 + 0.6);
    cairo_fill(cr);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_rectangle(cr, bar_left, bar_top, bar_width, bar_height);
  cairo_stroke(cr);
  std::vector<double> levels = nice_ticks(map.threshold_m, thickest, 5);
  const TickLabels level_labels = tick_labels(levels);
  for (std::size_t k = 0; k < levels.size(); ++k) {
    const double y = bar_top + bar_height * (1.0 - (levels[k] - map.threshold_m) / range);
    cairo_move_to(cr, bar_left + bar_width, y);
    cairo_line_to(cr, bar_left + bar_width + 5, y);
    cairo_stroke(cr);
    text(cr, bar_left + bar_width + 9, y + 4, level_labels.labels[k], 12);
  }
  char threshold_note[96];
  std::snprintf(threshold_note, sizeof threshold_note, "clear below %g m", map.threshold_m);
  text(cr, bar_left, bar_top + bar_height + 22, map.clear_note.empty() ? std::string(threshold_note) : map.clear_note, 12);
  draw_line_legend(cr, bar_left, bar_top + bar_height + 60, map, contour_step);
}

}  // namespace

std::vector<Ring> threshold_rings(const io::GridGeometry& grid, const std::string& crs_wkt, const std::vector<double>& values,
                                  double threshold) {
  std::string wkt;
  io::write_threshold_outline("", "Memory", grid, crs_wkt, values, threshold, &wkt);
  return io::rings_of_polygon_wkt(wkt);
}

void frame_map_over_terrain(DepositMap& map, const TriangleMesh* terrain) {
  const io::GridGeometry& grid = map.thickness_grid;
  double west = grid.origin_x, east = grid.origin_x + grid.columns * grid.cell_width;
  double north = grid.origin_y, south = grid.origin_y - grid.rows * grid.cell_height;
  for (const Ring& ring : map.surveyed_outline)
    for (const auto& p : ring) {
      west = std::min(west, p[0]);
      east = std::max(east, p[0]);
      south = std::min(south, p[1]);
      north = std::max(north, p[1]);
    }
  const double margin = 0.08 * std::max(east - west, north - south);
  const double shade_cell = std::max(grid.cell_width / 2.0, (east - west + 2 * margin) / 900.0);
  io::GridGeometry& area = map.terrain_grid;
  area.cell_width = area.cell_height = shade_cell;
  area.origin_x = west - margin;
  area.origin_y = north + margin;
  area.columns = static_cast<int>(std::ceil((east - west + 2 * margin) / shade_cell));
  area.rows = static_cast<int>(std::ceil((north - south + 2 * margin) / shade_cell));
  map.elevation = terrain != nullptr ? terrain_elevation(*terrain, area) : std::vector<double>(area.cell_count(), std::nan(""));
}

std::vector<io::ContourLine> write_deposit_map_png(const std::filesystem::path& path, const DepositMap& map, int width_px) {
  if (map.elevation.size() != map.terrain_grid.cell_count() || map.thickness.size() != map.thickness_grid.cell_count())
    throw std::invalid_argument("deposit map: one value per cell");
  const io::GridGeometry& area = map.terrain_grid;
  const double extent_x = area.columns * area.cell_width, extent_y = area.rows * area.cell_height;
  MapLayout layout;
  const double left = layout.left, top = layout.top, bottom = layout.bottom;
  double& map_width = layout.map_width;
  double& map_height = layout.map_height;
  map_width = width_px - left - layout.right;
  map_height = map_width * extent_y / extent_x;
  if (map_height > 1.3 * width_px) {  // a tall area: keep the picture from growing without bound
    map_height = 1.3 * width_px;
    map_width = map_height * extent_x / extent_y;
  }
  const int height_px = static_cast<int>(std::ceil(top + map_height + bottom));
  const MapFrame frame{left, top, map_width / extent_x, area.origin_x, area.origin_y};

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_px, height_px));
  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  // Map body, clipped to the frame.
  cairo_save(cr);
  cairo_rectangle(cr, left, top, map_width, map_height);
  cairo_clip(cr);
  cairo_set_source_rgb(cr, 0.93, 0.93, 0.93);
  cairo_paint(cr);
  const std::vector<double> shade = io::hillshade(area, map.elevation);
  paint_grid(
      cr, frame, area, shade,
      [](double s) {
        if (!std::isfinite(s)) return std::uint32_t{0};
        const double grey = 0.35 + 0.6 * s;
        return pack({grey, grey, grey}, 1.0);
      },
      CAIRO_FILTER_BILINEAR);
  double thickest = map.threshold_m;
  for (const double t : map.thickness)
    if (std::isfinite(t)) thickest = std::max(thickest, t);
  const double range = std::max(thickest - map.threshold_m, 1e-9);
  paint_grid(
      cr, frame, map.thickness_grid, map.thickness,
      [&](double t) {
        if (!map.classes.empty()) {
          const long k = std::isfinite(t) ? std::lround(t) : 0;
          if (k < 1 || k > static_cast<long>(map.classes.size())) return std::uint32_t{0};
          const auto& c = map.classes[static_cast<std::size_t>(k - 1)];
          return pack({c.r, c.g, c.b}, 0.85);
        }
        if (!(t >= map.threshold_m)) return std::uint32_t{0};
        return pack(viridis((t - map.threshold_m) / range), 0.85);
      },
      CAIRO_FILTER_NEAREST);
  const std::vector<double> levels = contour_levels(map.elevation, map.contour_lines);
  std::vector<io::ContourLine> contours = io::contour_lines(area, map.elevation, levels);
  const double contour_step = draw_contours(cr, frame, levels, contours);
  trace_rings(cr, frame, map.source_outline);
  use(cr, source_style);
  cairo_stroke(cr);
  trace_rings(cr, frame, map.surveyed_outline);
  use(cr, surveyed_style);
  cairo_stroke(cr);
  trace_rings(cr, frame, map.reference_outline);
  use(cr, reference_style);
  cairo_stroke(cr);
  trace_rings(cr, frame, map.simulated_outline);
  use(cr, simulated_style);
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);

  draw_scale_bar(cr, frame, layout, extent_x);
  draw_north_arrow(cr, layout);
  cairo_restore(cr);

  draw_frame_and_ticks(cr, frame, layout, map);
  draw_colour_bar_and_legend(cr, layout, map, thickest, contour_step);
  check_status(cr, path);
  write_png(surface.get(), path);
  return contours;
}

namespace {

/// The plot's axes: the data ranges, padded, and where they fall in pixels.
struct PlotAxes {
  double x_low = INFINITY, x_high = -INFINITY, y_low = INFINITY, y_high = -INFINITY;
  double left = 100, right = 30, top = 56, bottom = 70;
  double w = 0, h = 0;  ///< the axes' width and height [px]
  double px(double x) const { return left + (x - x_low) / (x_high - x_low) * w; }
  double py(double y) const { return top + (y_high - y) / (y_high - y_low) * h; }
};

/// The ranges of every finite point of `plot`, widened where flat and padded.
PlotAxes plot_axes(const LinePlot& plot, int width_px, int height_px) {
  PlotAxes axes;
  double &x_low = axes.x_low, &x_high = axes.x_high, &y_low = axes.y_low, &y_high = axes.y_high;
  for (const auto& s : plot.series) {
    if (s.x.size() != s.y.size()) throw std::invalid_argument("line plot: series '" + s.label + "' has unequal x and y");
    for (std::size_t k = 0; k < s.x.size(); ++k)
      if (std::isfinite(s.x[k]) && std::isfinite(s.y[k])) {
        x_low = std::min(x_low, s.x[k]);
        x_high = std::max(x_high, s.x[k]);
        y_low = std::min(y_low, s.y[k]);
        y_high = std::max(y_high, s.y[k]);
      }
  }
  if (!std::isfinite(x_low)) throw std::invalid_argument("line plot '" + plot.title + "': no finite point");
  if (plot.y_from_zero) {
    y_low = std::min(y_low, 0.0);
    y_high = std::max(y_high, 0.0);
  }
  const auto widen = [](double& low, double& high) {
    if (high - low <= 1e-12 * std::max(1.0, std::abs(high))) {
      low -= 0.5 * std::max(1.0, std::abs(low));
      high += 0.5 * std::max(1.0, std::abs(high));
    }
  };
  widen(x_low, x_high);
  widen(y_low, y_high);
  const double pad = 0.05 * (y_high - y_low);
  y_high += pad;
  if (!plot.y_from_zero || y_low < 0) y_low -= pad;
  const double x_pad = 0.03 * (x_high - x_low);
  x_low -= x_pad;
  x_high += x_pad;

  axes.w = width_px - axes.left - axes.right;
  axes.h = height_px - axes.top - axes.bottom;
  return axes;
}

/// Grid lines with their tick labels (powers of ten with `log_labels`), the frame, the axis
/// names and the title.
void draw_plot_axes(cairo_t* cr, const PlotAxes& axes, const LinePlot& plot, bool log_labels, int height_px) {
  const double x_low = axes.x_low, x_high = axes.x_high, y_low = axes.y_low, y_high = axes.y_high;
  const double left = axes.left, top = axes.top, w = axes.w, h = axes.h;
  const auto px = [&](double x) { return axes.px(x); };
  const auto py = [&](double y) { return axes.py(y); };
  const std::vector<double> x_ticks = nice_ticks(x_low, x_high, 6);
  std::vector<double> y_ticks;
  TickLabels y_labels;
  if (log_labels) {
    const double step = std::max(1.0, std::ceil((y_high - y_low) / 6.0));
    for (double t = std::ceil(y_low); t <= y_high + 1e-9; t += step) {
      y_ticks.push_back(t);
      char label[16];
      std::snprintf(label, sizeof label, "1e%d", static_cast<int>(t));
      y_labels.labels.push_back(label);
    }
  } else {
    y_ticks = nice_ticks(y_low, y_high, 6);
    y_labels = tick_labels(y_ticks);
  }
  const TickLabels x_labels = tick_labels(x_ticks);
  cairo_set_line_width(cr, 1);
  for (std::size_t k = 0; k < x_ticks.size(); ++k) {
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, px(x_ticks[k]), top);
    cairo_line_to(cr, px(x_ticks[k]), top + h);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, px(x_ticks[k]), top + h + 20, x_labels.labels[k], 13, Align::centre);
  }
  for (std::size_t k = 0; k < y_ticks.size(); ++k) {
    cairo_set_source_rgb(cr, 0.88, 0.88, 0.88);
    cairo_move_to(cr, left, py(y_ticks[k]));
    cairo_line_to(cr, left + w, py(y_ticks[k]));
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, left - 8, py(y_ticks[k]) + 4, y_labels.labels[k], 13, Align::right);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.2);
  cairo_rectangle(cr, left, top, w, h);
  cairo_stroke(cr);
  text(cr, left + w / 2, height_px - 18, plot.x_label + x_labels.factor, 14, Align::centre);
  text(cr, 24, top + h / 2, plot.y_label + y_labels.factor, 14, Align::centre, false, -std::numbers::pi / 2);
  text(cr, left, 34, plot.title, 18, Align::left, true);

}

/// The series as lines and markers, and the notes, clipped to the axes.
void draw_plot_series(cairo_t* cr, const PlotAxes& axes, const LinePlot& plot) {
  const double left = axes.left, top = axes.top, w = axes.w, h = axes.h;
  const auto px = [&](double x) { return axes.px(x); };
  const auto py = [&](double y) { return axes.py(y); };
  cairo_save(cr);
  cairo_rectangle(cr, left, top, w, h);
  cairo_clip(cr);
  for (std::size_t n = 0; n < plot.series.size(); ++n) {
    const PlotSeries& s = plot.series[n];
    const Colour c = series_colour(n);
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    cairo_set_line_width(cr, 2.2);
    if (s.line) {
      bool drawing = false;
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        if (!std::isfinite(s.x[k]) || !std::isfinite(s.y[k])) {
          drawing = false;
          continue;
        }
        if (drawing)
          cairo_line_to(cr, px(s.x[k]), py(s.y[k]));
        else
          cairo_move_to(cr, px(s.x[k]), py(s.y[k]));
        drawing = true;
      }
      cairo_stroke(cr);
    }
    if (s.markers)
      for (std::size_t k = 0; k < s.x.size(); ++k)
        if (std::isfinite(s.x[k]) && std::isfinite(s.y[k])) {
          cairo_new_path(cr);
          cairo_arc(cr, px(s.x[k]), py(s.y[k]), 5, 0, 2 * std::numbers::pi);
          cairo_fill(cr);
        }
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  for (const PlotNote& note : plot.notes) {
    if (!std::isfinite(note.x) || !std::isfinite(note.y)) continue;
    cairo_new_path(cr);  // the text before leaves a current point the arc would join
    cairo_arc(cr, px(note.x), py(note.y), 4.5, 0, 2 * std::numbers::pi);
    cairo_set_line_width(cr, 1.5);
    cairo_stroke(cr);
    const bool right_half = px(note.x) > left + 0.6 * w;
    text(cr, px(note.x) + (right_half ? -10 : 10), py(note.y) + 16, note.text, 13, right_half ? Align::right : Align::left);
  }
  cairo_restore(cr);
}

/// The legend for the named series, in the corner of the axes that covers the fewest points.
void draw_plot_legend(cairo_t* cr, const PlotAxes& axes, const LinePlot& plot) {
  const double left = axes.left, top = axes.top, w = axes.w, h = axes.h;
  const auto px = [&](double x) { return axes.px(x); };
  const auto py = [&](double y) { return axes.py(y); };
  std::size_t named = 0;
  for (const auto& s : plot.series) named += s.label.empty() ? 0 : 1;
  const double legend_width = 270, legend_height = 22.0 * named + 8;
  double legend_left = left + w - legend_width - 10, legend_top = top + 8, fewest = INFINITY;
  for (const auto& [corner_x, corner_y] : std::array<std::array<double, 2>, 4>{
           {{left + w - legend_width - 10, top + 8}, {left + 10, top + 8}, {left + w - legend_width - 10, top + h - legend_height - 8},
            {left + 10, top + h - legend_height - 8}}}) {
    double covered = 0;
    for (const auto& s : plot.series)
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        const double x = px(s.x[k]), y = py(s.y[k]);
        covered += x >= corner_x && x <= corner_x + legend_width && y >= corner_y && y <= corner_y + legend_height ? 1 : 0;
      }
    if (covered < fewest) {
      fewest = covered;
      legend_left = corner_x;
      legend_top = corner_y;
    }
  }
  double legend_y = legend_top + 20;
  for (std::size_t n = 0; n < plot.series.size(); ++n) {
    if (plot.series[n].label.empty()) continue;
    const Colour c = series_colour(n);
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
    cairo_rectangle(cr, legend_left, legend_y - 16, legend_width, 22);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, c.r, c.g, c.b);
    cairo_set_line_width(cr, 2.2);
    if (plot.series[n].line) {
      cairo_move_to(cr, legend_left + 10, legend_y - 5);
      cairo_line_to(cr, legend_left + 40, legend_y - 5);
      cairo_stroke(cr);
    }
    if (plot.series[n].markers) {
      cairo_new_path(cr);
      cairo_arc(cr, legend_left + 25, legend_y - 5, 5, 0, 2 * std::numbers::pi);
      cairo_fill(cr);
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(cr, legend_left + 50, legend_y, plot.series[n].label, 13);
    legend_y += 22;
  }
}

/// Draws `plot`; with `log_labels` its y values are already log10 of the data, the y ticks
/// fall on whole decades and read as powers of ten.
void draw_line_plot(const std::filesystem::path& path, const LinePlot& plot, int width_px, int height_px, bool log_labels) {
  const PlotAxes axes = plot_axes(plot, width_px, height_px);
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, width_px, height_px));
  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  draw_plot_axes(cr, axes, plot, log_labels, height_px);
  draw_plot_series(cr, axes, plot);
  draw_plot_legend(cr, axes, plot);
  check_status(cr, path);
  write_png(surface.get(), path);
}

}  // namespace

void write_line_plot_png(const std::filesystem::path& path, const LinePlot& plot, int width_px, int height_px) {
  if (!plot.log_y) {
    draw_line_plot(path, plot, width_px, height_px, false);
    return;
  }
  LinePlot decades = plot;
  decades.y_from_zero = false;
  const auto log_or_nan = [](double y) { return y > 0.0 && std::isfinite(y) ? std::log10(y) : std::nan(""); };
  for (auto& series : decades.series)
    for (double& y : series.y) y = log_or_nan(y);
  for (auto& note : decades.notes) note.y = log_or_nan(note.y);
  draw_line_plot(path, decades, width_px, height_px, true);
}

}  // namespace runout::post
