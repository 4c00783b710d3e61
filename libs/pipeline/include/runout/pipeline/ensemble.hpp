#pragma once
/// \file
/// The design of an ensemble: uncertain parameters with distributions, sampled into members by
/// Latin hypercube (McKay, Beckman & Conover 1979, "A comparison of three methods for selecting
/// values of input variables in the analysis of output from a computer code", Technometrics
/// 21:239-245), Monte Carlo, or a full grid, from a stated seed; and Spearman's rank correlation
/// for the influence of each parameter on a figure (docs/pipelines.md, "Ensembles"). No files.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace runout::pipeline {

/// One uncertain parameter.
struct ParameterDistribution {
  enum class Kind { uniform, normal, truncated_normal, log_uniform, list };
  std::string target;  ///< the override it sets, "stage.key" (dotted into structured options)
  std::string label;   ///< its short name in tables ("m0"); default: the target
  Kind kind = Kind::uniform;
  double low = 0.0, high = 0.0;      ///< bounds: uniform, log_uniform, truncated_normal
  double mean = 0.0, sd = 0.0;       ///< normal, truncated_normal
  std::vector<nlohmann::json> values;  ///< list: equally likely values
  int levels = 0;                    ///< grid sampling: the number of values (a list's own count)

  /// The value at cumulative probability u in [0, 1) (the inverse CDF; a list's values by
  /// equal shares of [0, 1)).
  nlohmann::json at(double u) const;
};

/// How the members are drawn.
struct EnsembleDesign {
  enum class Sampling { latin_hypercube, monte_carlo, grid };
  std::vector<ParameterDistribution> parameters;
  Sampling sampling = Sampling::latin_hypercube;
  std::size_t members = 0;
  std::uint64_t seed = 0;
};

/// The design from an ensemble's options ("parameters", "sampling", "members", "seed"). Every
/// distribution and bound is checked. \throws ConfigError naming `where` and the key.
EnsembleDesign parse_ensemble_design(const nlohmann::json& options, const std::string& where);

/// Each member's values, one per parameter in design order. Latin hypercube: each parameter's
/// [0, 1) cut into `members` equal strata, one draw in each, the strata shuffled independently
/// per parameter; Monte Carlo: independent uniform draws; grid: every combination of each
/// parameter's `levels` values at the strata's midpoints (a list's own values), the first
/// parameter varying slowest. The same design gives the same members on every machine (the
/// generator is SplitMix64 and the draws are made without the standard library's distributions,
/// whose output the C++ standard leaves to each implementation).
std::vector<std::vector<nlohmann::json>> sample_members(const EnsembleDesign& design);

/// The standard normal quantile Phi^-1(p), p in (0, 1), by Boost.Math (since 2026-12-24; the
/// hand-written Acklam approximation before it agreed to about 1e-15); -inf, +inf at 0, 1.
double inverse_normal_cdf(double p);

/// Spearman's rank correlation of x and y (average ranks for ties) over the pairs where both
/// are finite; NaN with fewer than 3 such pairs or a constant side.
double spearman_rank_correlation(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace runout::pipeline
