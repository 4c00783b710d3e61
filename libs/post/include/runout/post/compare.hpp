#pragma once
/// \file
/// Comparison of a simulated deposit outline with a surveyed one, as r.avaflow
/// reports it (Mergili, Fischer, Krenn & Pudasaini 2017, "r.avaflow v1, an advanced open-source
/// computational framework for the propagation and interaction of two-phase mass flows",
/// Geosci. Model Dev. 10:553-569, doi:10.5194/gmd-10-553-2017): with TP the area of both, FP
/// simulated only, FN surveyed only and TN the rest of the study area,
///   CSI = TP / (TP + FP + FN), D2PC = sqrt((1 - TPR)^2 + FPR^2), TPR = TP / (TP + FN),
///   FPR = FP / (FP + TN), FoC = (TP + FP) / (TP + FN);
/// plus IoU, precision TP / (TP + FP), recall TPR, and the largest (Hausdorff) and mean
/// distance between the two outlines' boundaries.

#include <array>
#include <string>
#include <vector>

namespace runout::post {

struct OutlineComparison {
  double simulated_area = 0, surveyed_area = 0;  ///< [m^2]
  double area_ratio = 0;                         ///< simulated / surveyed
  double true_positive = 0, false_positive = 0, false_negative = 0, true_negative = 0;  ///< areas [m^2]
  double intersection_over_union = 0;
  double critical_success_index = 0;
  double precision = 0, recall = 0;
  double false_positive_rate = 0;                   ///< NaN without a study area
  double distance_to_perfect_classification = 0;   ///< D2PC; NaN without a study area
  double factor_of_conservativeness = 0;           ///< FoC
  double hausdorff_distance = 0;                   ///< largest distance between the boundaries [m]
  double mean_distance = 0;                        ///< mean of both ways' mean boundary distance [m]
};

/// Compares two (multi)polygons given as WKT in the same projected CRS. \param[in]
/// study_area [m^2] the area TN is counted in (0: FPR and D2PC are NaN). \param[in] step [m]
/// the boundaries are sampled at most this far apart (every vertex included) for the distances.
/// \throws std::invalid_argument for WKT that is not a valid polygon or multipolygon.
OutlineComparison compare_outlines(const std::string& simulated_wkt, const std::string& surveyed_wkt, double study_area, double step);

}  // namespace runout::post
