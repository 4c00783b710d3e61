#include "runout/post/compare.hpp"

#include <ogr_geometry.h>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace runout::post {

namespace {

using GeometryPtr = std::unique_ptr<OGRGeometry, void (*)(OGRGeometry*)>;
void destroy(OGRGeometry* g) { OGRGeometryFactory::destroyGeometry(g); }
GeometryPtr own(OGRGeometry* g) { return GeometryPtr(g, destroy); }

GeometryPtr from_wkt(const std::string& wkt, const char* what) {
  OGRGeometry* geometry = nullptr;
  if (OGRGeometryFactory::createFromWkt(wkt.c_str(), nullptr, &geometry) != OGRERR_NONE || geometry == nullptr)
    throw std::invalid_argument(std::string(what) + " outline: not WKT");
  const auto type = wkbFlatten(geometry->getGeometryType());
  if (type != wkbPolygon && type != wkbMultiPolygon) {
    destroy(geometry);
    throw std::invalid_argument(std::string(what) + " outline: not a polygon");
  }
  return own(geometry);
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

/// Largest and length-weighted mean distance from the boundary samples of `from` to the
/// boundary of `to`.
std::pair<double, double> boundary_distances(const OGRGeometry* from, const OGRGeometry* to, double step) {
  std::vector<std::array<double, 3>> samples;
  sample_boundary(from, step, samples);
  const auto boundary = own(to->Boundary());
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

}  // namespace

OutlineComparison compare_outlines(const std::string& simulated_wkt, const std::string& surveyed_wkt, double study_area, double step) {
  if (!(step > 0)) throw std::invalid_argument("outline comparison: the sampling step must be positive");
  const auto simulated = from_wkt(simulated_wkt, "simulated");
  const auto surveyed = from_wkt(surveyed_wkt, "surveyed");
  OutlineComparison c;
  c.simulated_area = area_of(simulated.get());
  c.surveyed_area = area_of(surveyed.get());
  const auto both = own(simulated->Intersection(surveyed.get()));
  c.true_positive = area_of(both.get());
  c.false_positive = c.simulated_area - c.true_positive;
  c.false_negative = c.surveyed_area - c.true_positive;
  const double union_area = c.true_positive + c.false_positive + c.false_negative;
  c.area_ratio = c.surveyed_area > 0 ? c.simulated_area / c.surveyed_area : std::numeric_limits<double>::quiet_NaN();
  c.intersection_over_union = union_area > 0 ? c.true_positive / union_area : 0.0;
  c.critical_success_index = c.intersection_over_union;  // TP / (TP + FP + FN): the same areas
  c.precision = c.simulated_area > 0 ? c.true_positive / c.simulated_area : 0.0;
  c.recall = c.surveyed_area > 0 ? c.true_positive / c.surveyed_area : 0.0;
  c.factor_of_conservativeness = c.surveyed_area > 0 ? c.simulated_area / c.surveyed_area : std::numeric_limits<double>::quiet_NaN();
  if (study_area > union_area) {
    c.true_negative = study_area - union_area;
    c.false_positive_rate = c.false_positive / (c.false_positive + c.true_negative);
    c.distance_to_perfect_classification = std::hypot(1.0 - c.recall, c.false_positive_rate);
  } else {
    c.true_negative = c.false_positive_rate = c.distance_to_perfect_classification = std::numeric_limits<double>::quiet_NaN();
  }
  const auto [largest_ab, mean_ab] = boundary_distances(simulated.get(), surveyed.get(), step);
  const auto [largest_ba, mean_ba] = boundary_distances(surveyed.get(), simulated.get(), step);
  c.hausdorff_distance = std::max(largest_ab, largest_ba);
  c.mean_distance = 0.5 * (mean_ab + mean_ba);
  return c;
}

std::string rings_to_wkt(const std::vector<std::vector<std::array<double, 3>>>& rings) {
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
  char* text = nullptr;
  result->exportToWkt(&text);
  std::string wkt(text);
  CPLFree(text);
  return wkt;
}

}  // namespace runout::post
