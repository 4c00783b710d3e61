#include "runout/pipeline/ensemble.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <boost/math/distributions/normal.hpp>

#include "runout/core/error.hpp"

namespace runout::pipeline {

namespace {

using nlohmann::json;

/// The most members an ensemble may have: each is a chain of stages with its own folders.
constexpr std::size_t kMostMembers = 10000;

/// The standard normal distribution of Boost.Math (mean 0, standard deviation 1).
const boost::math::normal standard_normal;

/// Phi(z), the standard normal CDF.
double normal_cdf(double z) { return boost::math::cdf(standard_normal, z); }

/// SplitMix64 (Steele, Lea & Flood 2014): a small generator whose output is fixed by its seed.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1), from the top 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

 private:
  std::uint64_t state_;
};

double number(const json& spec, const char* key, const std::string& where) {
  if (!spec.contains(key) || !spec.at(key).is_number() || !std::isfinite(spec.at(key).get<double>()))
    throw ConfigError(where + "/" + key + ": needs a finite number");
  return spec.at(key).get<double>();
}

ParameterDistribution parse_distribution(const std::string& target, const json& spec, bool grid, const std::string& where) {
  if (!spec.is_object() || !spec.contains("distribution") || !spec.at("distribution").is_string())
    throw ConfigError(where + ": needs {\"distribution\": \"uniform\" | \"normal\" | \"truncated_normal\" | \"log_uniform\" | \"list\", ...}");
  ParameterDistribution p;
  p.target = target;
  p.label = spec.value("label", target);
  const std::string kind = spec.at("distribution").get<std::string>();
  std::vector<std::string> allowed = {"distribution", "label", "levels"};
  if (kind == "uniform" || kind == "log_uniform") {
    p.kind = kind == "uniform" ? ParameterDistribution::Kind::uniform : ParameterDistribution::Kind::log_uniform;
    p.low = number(spec, "low", where);
    p.high = number(spec, "high", where);
    allowed.insert(allowed.end(), {"low", "high"});
    if (!(p.low < p.high)) throw ConfigError(where + ": low must be below high");
    if (kind == "log_uniform" && !(p.low > 0.0)) throw ConfigError(where + "/low: a log-uniform distribution needs low > 0");
  } else if (kind == "normal" || kind == "truncated_normal") {
    p.kind = kind == "normal" ? ParameterDistribution::Kind::normal : ParameterDistribution::Kind::truncated_normal;
    p.mean = number(spec, "mean", where);
    p.sd = number(spec, "sd", where);
    allowed.insert(allowed.end(), {"mean", "sd"});
    if (!(p.sd > 0.0)) throw ConfigError(where + "/sd: must be > 0");
    if (kind == "truncated_normal") {
      p.low = number(spec, "low", where);
      p.high = number(spec, "high", where);
      allowed.insert(allowed.end(), {"low", "high"});
      if (!(p.low < p.high)) throw ConfigError(where + ": low must be below high");
      if (!(normal_cdf((p.high - p.mean) / p.sd) - normal_cdf((p.low - p.mean) / p.sd) > 1e-12))
        throw ConfigError(where + ": [low, high] holds no probability of the normal distribution (more than 7 sd from the mean)");
    }
  } else if (kind == "list") {
    p.kind = ParameterDistribution::Kind::list;
    if (!spec.contains("values") || !spec.at("values").is_array() || spec.at("values").empty())
      throw ConfigError(where + "/values: a list distribution needs a non-empty array of values");
    p.values.assign(spec.at("values").begin(), spec.at("values").end());
    allowed.push_back("values");
  } else {
    throw ConfigError(where + "/distribution: '" + kind + "' is none of uniform, normal, truncated_normal, log_uniform, list");
  }
  for (const auto& [key, value] : spec.items())
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
      throw ConfigError(where + "/" + key + ": is not a key of a " + kind + " distribution");
  if (spec.contains("levels")) {
    if (!grid) throw ConfigError(where + "/levels: only for sampling grid");
    if (p.kind == ParameterDistribution::Kind::list) throw ConfigError(where + "/levels: a list's levels are its values");
    if (!spec.at("levels").is_number_integer() || spec.at("levels").get<long long>() < 1 || spec.at("levels").get<long long>() > 1000)
      throw ConfigError(where + "/levels: must be an integer in [1, 1000]");
    p.levels = spec.at("levels").get<int>();
  } else if (grid) {
    if (p.kind != ParameterDistribution::Kind::list) throw ConfigError(where + "/levels: sampling grid needs the number of values");
  }
  if (p.kind == ParameterDistribution::Kind::list) p.levels = static_cast<int>(p.values.size());
  return p;
}

/// Average ranks (1-based) of `values`, ties sharing the mean of their ranks.
std::vector<double> ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> rank(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && values[order[j + 1]] == values[order[i]]) ++j;
    const double shared = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) rank[order[k]] = shared;
    i = j + 1;
  }
  return rank;
}

}  // namespace

json ParameterDistribution::at(double u) const {
  switch (kind) {
    case Kind::uniform: return low + u * (high - low);
    case Kind::log_uniform: return std::exp(std::log(low) + u * (std::log(high) - std::log(low)));
    case Kind::normal: return mean + sd * inverse_normal_cdf(std::clamp(u, 1e-300, 1.0 - 1e-16));
    case Kind::truncated_normal: {
      const double a = normal_cdf((low - mean) / sd), b = normal_cdf((high - mean) / sd);
      const double x = mean + sd * inverse_normal_cdf(std::clamp(a + u * (b - a), 1e-300, 1.0 - 1e-16));
      return std::clamp(x, low, high);  // round-off at the tails
    }
    case Kind::list: return values[std::min(values.size() - 1, static_cast<std::size_t>(u * static_cast<double>(values.size())))];
  }
  return nullptr;
}

EnsembleDesign parse_ensemble_design(const json& options, const std::string& where) {
  EnsembleDesign design;
  const std::string sampling = options.value("sampling", "latin_hypercube");
  if (sampling == "latin_hypercube") design.sampling = EnsembleDesign::Sampling::latin_hypercube;
  else if (sampling == "monte_carlo") design.sampling = EnsembleDesign::Sampling::monte_carlo;
  else if (sampling == "grid") design.sampling = EnsembleDesign::Sampling::grid;
  else throw ConfigError(where + "/sampling: '" + sampling + "' is none of latin_hypercube, monte_carlo, grid");
  const bool grid = design.sampling == EnsembleDesign::Sampling::grid;
  if (!options.contains("parameters") || !options.at("parameters").is_object() || options.at("parameters").empty())
    throw ConfigError(where + "/parameters: needs an object of uncertain parameters, {\"stage.key\": {\"distribution\": ...}}");
  for (const auto& [target, spec] : options.at("parameters").items())
    design.parameters.push_back(parse_distribution(target, spec, grid, where + "/parameters/" + target));
  if (grid) {
    double product = 1.0;
    for (const auto& p : design.parameters) product *= p.levels;
    if (product > static_cast<double>(kMostMembers))
      throw ConfigError(where + "/parameters: the grid has " + std::to_string(static_cast<long long>(product)) + " members, more than " +
                        std::to_string(kMostMembers));
    design.members = static_cast<std::size_t>(product);
    if (options.contains("members") && options.at("members") != design.members)
      throw ConfigError(where + "/members: a grid has the product of its levels, " + std::to_string(design.members));
    if (options.contains("seed")) throw ConfigError(where + "/seed: a grid draws nothing at random");
    return design;
  }
  if (!options.contains("members") || !options.at("members").is_number_integer() || options.at("members").get<long long>() < 2 ||
      options.at("members").get<long long>() > static_cast<long long>(kMostMembers))
    throw ConfigError(where + "/members: needs an integer in [2, " + std::to_string(kMostMembers) + "]");
  design.members = options.at("members").get<std::size_t>();
  if (!options.contains("seed") || !options.at("seed").is_number_integer() ||
      (!options.at("seed").is_number_unsigned() && options.at("seed").get<long long>() < 0))
    throw ConfigError(where + "/seed: needs a non-negative integer (a stated seed makes the members reproducible)");
  design.seed = options.at("seed").get<std::uint64_t>();
  return design;
}

std::vector<std::vector<json>> sample_members(const EnsembleDesign& design) {
  const std::size_t n = design.members, parameters = design.parameters.size();
  std::vector<std::vector<json>> members(n, std::vector<json>(parameters));
  if (design.sampling == EnsembleDesign::Sampling::grid) {
    for (std::size_t m = 0; m < n; ++m) {
      std::size_t rest = m;
      for (std::size_t k = parameters; k-- > 0;) {
        const ParameterDistribution& p = design.parameters[k];
        const std::size_t level = rest % static_cast<std::size_t>(p.levels);
        rest /= static_cast<std::size_t>(p.levels);
        members[m][k] = p.kind == ParameterDistribution::Kind::list ? p.values[level] : p.at((static_cast<double>(level) + 0.5) / p.levels);
      }
    }
    return members;
  }
  SplitMix64 generator(design.seed);
  for (std::size_t k = 0; k < parameters; ++k) {
    std::vector<std::size_t> stratum(n);
    std::iota(stratum.begin(), stratum.end(), 0);
    if (design.sampling == EnsembleDesign::Sampling::latin_hypercube)
      for (std::size_t i = n; i-- > 1;) {  // Fisher-Yates
        const std::size_t j = std::min(i, static_cast<std::size_t>(generator.uniform() * static_cast<double>(i + 1)));
        std::swap(stratum[i], stratum[j]);
      }
    for (std::size_t m = 0; m < n; ++m) {
      const double u = design.sampling == EnsembleDesign::Sampling::latin_hypercube
                           ? (static_cast<double>(stratum[m]) + generator.uniform()) / static_cast<double>(n)
                           : generator.uniform();
      members[m][k] = design.parameters[k].at(u);
    }
  }
  return members;
}

double inverse_normal_cdf(double p) {
  if (!(p > 0.0 && p < 1.0)) return p == 0.0 ? -INFINITY : p == 1.0 ? INFINITY : std::nan("");
  return boost::math::quantile(standard_normal, p);
}

double spearman_rank_correlation(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> xs, ys;
  for (std::size_t i = 0; i < std::min(x.size(), y.size()); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) {
      xs.push_back(x[i]);
      ys.push_back(y[i]);
    }
  if (xs.size() < 3) return std::nan("");
  const std::vector<double> rx = ranks(xs), ry = ranks(ys);
  const double mean = 0.5 * static_cast<double>(rx.size() + 1);
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < rx.size(); ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  return sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : std::nan("");
}

}  // namespace runout::pipeline
