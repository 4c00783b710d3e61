// The ensemble's design: the normal quantile against tabulated values, the Latin hypercube's
// one draw per stratum, reproducibility from the seed, the grid's combinations, Spearman's
// rank correlation computed by hand, and one-line errors for bad distributions.

#include "runout/pipeline/ensemble.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "runout/core/error.hpp"

namespace {

using nlohmann::json;
using runout::pipeline::parse_ensemble_design;
using runout::pipeline::sample_members;

TEST(Ensemble, NormalQuantilesMatchTheTables) {
  // Abramowitz & Stegun (1964), Table 26.5, and the 1e-10 tail to 16 digits.
  EXPECT_NEAR(runout::pipeline::inverse_normal_cdf(0.5), 0.0, 1e-15);
  EXPECT_NEAR(runout::pipeline::inverse_normal_cdf(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(runout::pipeline::inverse_normal_cdf(0.025), -1.959963984540054, 1e-13);
  EXPECT_NEAR(runout::pipeline::inverse_normal_cdf(0.8413447460685429), 1.0, 1e-13);
  EXPECT_NEAR(runout::pipeline::inverse_normal_cdf(1e-10), -6.361340902404056, 1e-11);
}

TEST(Ensemble, LatinHypercubeDrawsOncePerStratumAndTheSeedFixesTheMembers) {
  const json options = {{"members", 20},
                        {"seed", 7},
                        {"parameters",
                         {{"fill.m0", {{"distribution", "uniform"}, {"low", 0.0}, {"high", 1.0}}},
                          {"simulate.friction", {{"distribution", "log_uniform"}, {"low", 1.0}, {"high", 100.0}}},
                          {"simulate.phi", {{"distribution", "truncated_normal"}, {"mean", 20.0}, {"sd", 5.0}, {"low", 15.0}, {"high", 22.0}}}}}};
  const auto design = parse_ensemble_design(options, "p.json: /stages/6/options");
  ASSERT_EQ(design.parameters.size(), 3u);
  EXPECT_EQ(design.parameters[0].target, "fill.m0") << "parameters in key order";
  const auto members = sample_members(design);
  ASSERT_EQ(members.size(), 20u);
  // Each of the 20 strata of [0, 1) holds one member: of the uniform's value, and of log10 of
  // the log-uniform's over its two decades.
  std::set<int> uniform_strata, log_strata;
  for (const auto& m : members) {
    uniform_strata.insert(static_cast<int>(std::floor(m[0].get<double>() * 20)));
    log_strata.insert(static_cast<int>(std::floor(std::log10(m[1].get<double>()) / 2.0 * 20)));
    EXPECT_GE(m[2].get<double>(), 15.0);
    EXPECT_LE(m[2].get<double>(), 22.0);
  }
  EXPECT_EQ(uniform_strata.size(), 20u);
  EXPECT_EQ(log_strata.size(), 20u);
  EXPECT_EQ(sample_members(design), members) << "the same seed gives the same members";
  auto other = options;
  other["seed"] = 8;
  EXPECT_NE(sample_members(parse_ensemble_design(other, "p.json")), members);
  // Monte Carlo: independent draws, 4000 of a uniform: mean 0.5 within 4 standard errors (0.0046).
  auto monte_carlo = options;
  monte_carlo["sampling"] = "monte_carlo";
  monte_carlo["members"] = 4000;
  double sum = 0.0;
  for (const auto& m : sample_members(parse_ensemble_design(monte_carlo, "p.json"))) sum += m[0].get<double>();
  EXPECT_NEAR(sum / 4000.0, 0.5, 4.0 * std::sqrt(1.0 / 12.0 / 4000.0));
}

TEST(Ensemble, GridTakesEveryCombinationAtTheStrataMidpoints) {
  const json options = {{"sampling", "grid"},
                        {"parameters",
                         {{"a.x", {{"distribution", "uniform"}, {"low", 0.0}, {"high", 1.0}, {"levels", 2}}},
                          {"b.y", {{"distribution", "list"}, {"values", {"dense", "loose", "mixed"}}}}}}};
  const auto design = parse_ensemble_design(options, "p.json");
  EXPECT_EQ(design.members, 6u);
  const auto members = sample_members(design);
  const std::vector<std::vector<json>> expected = {{0.25, "dense"}, {0.25, "loose"}, {0.25, "mixed"},
                                                   {0.75, "dense"}, {0.75, "loose"}, {0.75, "mixed"}};
  EXPECT_EQ(members, expected);
}

TEST(Ensemble, SpearmanRankCorrelationByHand) {
  using runout::pipeline::spearman_rank_correlation;
  // A monotone, non-linear relation is +1; reversed, -1.
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4, 5}, {1, 8, 27, 64, 125}), 1.0, 1e-15);
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4, 5}, {9, 7, 5, 3, 1}), -1.0, 1e-15);
  // Ties share their mean rank: y = 5, 6, 7, 8, 7 has ranks 1, 2, 3.5, 5, 3.5; with x's ranks
  // 1..5 the covariance sum is 8, the square sums 10 and 9.5: rho = 8 / sqrt(95).
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4, 5}, {5, 6, 7, 8, 7}), 8.0 / std::sqrt(95.0), 1e-15);
  // Pairs with a missing figure are left out; too few pairs, or a constant side, give NaN.
  EXPECT_NEAR(spearman_rank_correlation({1, 2, 3, 4}, {1, 2, NAN, 4}), 1.0, 1e-15);
  EXPECT_TRUE(std::isnan(spearman_rank_correlation({1, 2}, {2, 1})));
  EXPECT_TRUE(std::isnan(spearman_rank_correlation({1, 2, 3}, {4, 4, 4})));
}

TEST(Ensemble, BadDistributionsAreOneLineErrorsNamingTheKey) {
  const auto error_of = [](const json& options) {
    try {
      parse_ensemble_design(options, "p.json: /stages/6/options");
    } catch (const runout::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const json uniform = {{"distribution", "uniform"}, {"low", 0.0}, {"high", 1.0}};
  const auto with = [&](const json& spec) { return json{{"members", 8}, {"seed", 1}, {"parameters", {{"fill.m0", spec}}}}; };
  EXPECT_NE(error_of(with({{"distribution", "uniform"}, {"low", 1.0}, {"high", 1.0}})).find("/parameters/fill.m0: low must be below high"),
            std::string::npos);
  EXPECT_NE(error_of(with({{"distribution", "normal"}, {"mean", 1.0}, {"sd", 0.0}})).find("/parameters/fill.m0/sd: must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of(with({{"distribution", "log_uniform"}, {"low", 0.0}, {"high", 1.0}})).find("needs low > 0"), std::string::npos);
  EXPECT_NE(error_of(with({{"distribution", "triangular"}})).find("'triangular' is none of"), std::string::npos);
  EXPECT_NE(error_of(with({{"distribution", "uniform"}, {"low", 0.0}, {"high", 1.0}, {"mean", 0.5}})).find("/mean: is not a key of a uniform"),
            std::string::npos);
  EXPECT_NE(error_of(with({{"distribution", "truncated_normal"}, {"mean", 0.0}, {"sd", 1.0}, {"low", 9.0}, {"high", 10.0}}))
                .find("holds no probability"),
            std::string::npos);
  EXPECT_NE(error_of({{"members", 8}, {"parameters", {{"fill.m0", uniform}}}}).find("/seed: needs a non-negative integer"), std::string::npos);
  EXPECT_NE(error_of({{"members", 1}, {"seed", 1}, {"parameters", {{"fill.m0", uniform}}}}).find("/members: needs an integer in [2, 10000]"),
            std::string::npos);
  EXPECT_NE(error_of({{"sampling", "grid"}, {"parameters", {{"fill.m0", uniform}}}}).find("/levels: sampling grid needs"), std::string::npos);
  EXPECT_NE(error_of({{"members", 8}, {"seed", 1}, {"parameters", json::object()}}).find("/parameters: needs an object"), std::string::npos);
}

}  // namespace
