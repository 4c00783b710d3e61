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
#include <filesystem>
#include <optional>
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

/// The deposit outline a post stage wrote into `post_folder` (deposit_outline.gpkg) as WKT in
/// its CRS; nothing if that folder holds none.
/// \throws InputDataError if the file is there but cannot be read as polygons.
std::optional<std::string> read_deposit_outline(const std::filesystem::path& post_folder);

/// Comparison of a simulated thickness raster with a reference raster on the same grid (another
/// model's deposit or maximum thickness, or a DEM of difference): the footprints at a
/// threshold each, as in OutlineComparison but by cells, and the thickness differences
/// simulated - reference over the union of the footprints.
struct RasterComparison {
  std::size_t compared_cells = 0;     ///< cells where the reference has a value
  std::size_t outside_reference = 0;  ///< cells beyond the reference's extent (not compared)
  double simulated_volume_outside_reference = 0;  ///< [m^3] of the simulation in those cells
  double simulated_area = 0, reference_area = 0;  ///< footprints [m^2]
  double true_positive = 0, false_positive = 0, false_negative = 0;  ///< areas [m^2]
  double intersection_over_union = 0;  ///< TP / (TP + FP + FN); the CSI of a binary map is the same number
  double hit_rate = 0;                 ///< TP / (TP + FN) (recall, probability of detection)
  double false_alarm_ratio = 0;        ///< FP / (TP + FP)
  double thickness_bias = 0;           ///< mean of simulated - reference over the union [m]
  double thickness_rmse = 0;           ///< root mean square of the same [m]
  double thickness_mae = 0;            ///< mean absolute difference over the union [m]
  double simulated_volume = 0, reference_volume = 0;  ///< over the compared cells [m^3]
  /// The reference's footprint beyond the simulation's grid, counted as missed [m^2].
  double reference_area_beyond_grid = 0;
};

/// The reference's cells that lie beyond the simulation's grid (their centres outside it): each
/// one's thickness [m] and the area of one cell [m^2]. Beyond the grid the simulation has no
/// deposit, so a reference cell there above its threshold is a miss; leaving them out had read
/// an IoU of 0.777 where the same rasters on the reference's whole grid give 0.726.
struct ReferenceBeyondGrid {
  std::vector<double> thickness;
  double cell_area = 0;
};

/// \param[in] simulated, reference thickness per cell [m] of the same grid; NaN in `reference`
/// marks a cell beyond its extent (left out and counted), NaN in `simulated` is no deposit.
/// \param[in] cell_area [m^2]. A cell is in a footprint at or above its threshold [m].
/// \param[in] beyond the reference beyond the grid: the comparison is over the union of both
/// footprints, and the means over the union are weighted by area.
/// \throws std::invalid_argument if the sizes differ or no cell is compared.
RasterComparison compare_rasters(const std::vector<double>& simulated, const std::vector<float>& reference, double cell_area,
                                 double simulated_threshold, double reference_threshold, const ReferenceBeyondGrid& beyond = {});

}  // namespace runout::post
