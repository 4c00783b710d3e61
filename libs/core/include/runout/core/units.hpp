#pragma once
/// \file
/// Unit conversions used at the input/output edge. Inside the code everything is SI
/// (m, s, kg, Pa) and angles are radians; degrees and feet appear only in files users write.

#include <numbers>

namespace runout::units {

inline constexpr double kFootInMetres = 0.3048;             ///< international foot [m]
inline constexpr double kUsSurveyFootInMetres = 1200.0 / 3937.0;  ///< US survey foot [m]
inline constexpr double kStandardGravity = 9.81;             ///< |g| [m/s^2], docs/model.md convention

/// Degrees to radians.
constexpr double deg_to_rad(double degrees) { return degrees * std::numbers::pi / 180.0; }
/// Radians to degrees.
constexpr double rad_to_deg(double radians) { return radians * 180.0 / std::numbers::pi; }

}  // namespace runout::units
