#include "runout/site/shenzhen_site.hpp"

#include <algorithm>
#include <cmath>

namespace runout::site {

namespace {

// Parameters of docs/shenzhen_site.md section 5 (sources and reasons there).
constexpr double pit_floor_m = 50.0;             // z_f (assumption: a hillside quarry)
constexpr double lip_height_m = 17.0;            // Delta_lip: the lip above the pit floor (Liang et al. 2017)
constexpr double inner_face_length_m = 40.0;     // L_i
constexpr double outer_slope_length_m = 101.0;   // L_o: largest slope 1.5 * 27 / 101 -> 21.85 deg ("up to 22 deg")
constexpr double plain_m = 40.0;                 // z_p at the foot of the slope (assumption)
constexpr double south_floor_end_m = -158.0;     // y_sw: tuned for a fill of 6.04e6 m^3
constexpr double south_wall_slope = 0.6;         // k_s
constexpr double side_wall_slope = 0.8;          // k_w
constexpr double pit_half_width_m = 140.0;       // a_pit
constexpr double gap_half_width_m = 70.0;        // a_gap
constexpr double taper_length_m = 150.0;         // L_a
constexpr double gap_widening = 0.25;            // f_gap, per side
constexpr double hill_relief_m = 180.0;          // R_h
constexpr double hill_front_south_m = -400.0, hill_front_north_m = 300.0;  // y_h0, y_h1
// Section 6: the landfill (Liang et al. 2017: 160 m south, 46 m north, 40 % average gradient).
constexpr double fill_top_m = 160.0, fill_edge_m = 46.0, fill_gradient = 0.4;

/// Smoothstep t^2 (3 - 2t) with t clamped to [0, 1]: C1 joins between the profile's pieces.
double smooth(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double floor_half_width(double y) {
  if (y <= -taper_length_m) return pit_half_width_m;
  if (y <= 0.0) return gap_half_width_m + (pit_half_width_m - gap_half_width_m) * (-y / taper_length_m);
  return gap_half_width_m + gap_widening * y;
}

double hills(double y, double plain_fall) {
  return plain_m - plain_fall * std::max(0.0, y - outer_slope_length_m) +
         hill_relief_m * smooth((hill_front_north_m - y) / (hill_front_north_m - hill_front_south_m));
}

}  // namespace

double centreline_elevation(double y, double plain_fall) {
  if (y < south_floor_end_m) return pit_floor_m + south_wall_slope * (south_floor_end_m - y);
  if (y <= -inner_face_length_m) return pit_floor_m;
  if (y <= 0.0) return pit_floor_m + lip_height_m * smooth((y + inner_face_length_m) / inner_face_length_m);
  if (y <= outer_slope_length_m) return plain_m + (pit_floor_m + lip_height_m - plain_m) * (1.0 - smooth(y / outer_slope_length_m));
  return plain_m - plain_fall * (y - outer_slope_length_m);
}

double bedrock_elevation(double x, double y, double plain_fall) {
  return std::min(hills(y, plain_fall), centreline_elevation(y, plain_fall) + side_wall_slope * std::max(0.0, std::abs(x) - floor_half_width(y)));
}

double landfill_toe_y() {
  // The slope below the lip falls monotonically from 67 m to 40 m: bisection for 46 m.
  double north = outer_slope_length_m, south = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double middle = 0.5 * (north + south);
    (centreline_elevation(middle) > fill_edge_m ? south : north) = middle;
  }
  return 0.5 * (north + south);
}

double landfill_top(double y, int terraces) {
  static const double toe = landfill_toe_y();
  const double rise = toe - y;  // distance south of the toe [m]
  if (terraces <= 0) return std::min(fill_top_m, fill_edge_m + fill_gradient * rise);
  // Benches of equal rise and run, each a 1:2 face between half-berms of a tenth of the run.
  const double bench_rise = (fill_top_m - fill_edge_m) / terraces, bench_run = bench_rise / fill_gradient;
  if (rise >= terraces * bench_run) return fill_top_m;
  const double bench = std::floor(rise / bench_run), within = rise - bench * bench_run;
  const double berm = 0.1 * bench_run;
  return fill_edge_m + bench_rise * bench + bench_rise * std::clamp((within - berm) / (bench_run - 2 * berm), 0.0, 1.0);
}

double fill_thickness(double x, double y, int terraces) {
  if (y > landfill_toe_y()) return 0.0;
  return std::max(0.0, landfill_top(y, terraces) - bedrock_elevation(x, y));
}

std::vector<std::array<double, 2>> reconstructed_deposit_outline() {
  // East side from the crown to the toe (docs/shenzhen_site.md section 8): a head scar in the
  // fill, the 150 m neck at the lip crest, a fan 630 m wide at y = 600 m.
  static constexpr std::array<std::array<double, 2>, 29> east{{{0, -160},  {60, -155},  {100, -145}, {130, -125}, {140, -100}, {135, -75},
                                                               {120, -50}, {98, -25},   {75, 0},     {80, 50},    {90, 100},   {100, 150},
                                                               {112, 200}, {128, 250},  {145, 300},  {170, 350},  {200, 400},  {235, 450},
                                                               {270, 500}, {302, 550},  {315, 600},  {310, 650},  {285, 700},  {248, 750},
                                                               {198, 800}, {148, 850},  {85, 900},   {45, 925},   {0, 940}}};
  std::vector<std::array<double, 2>> ring(east.begin(), east.end());
  for (std::size_t k = east.size() - 2; k >= 1; --k) ring.push_back({-east[k][0], east[k][1]});
  return ring;
}

}  // namespace runout::site
