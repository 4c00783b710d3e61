#include <gtest/gtest.h>

#include "runout/core/error.hpp"
#include "runout/core/options.hpp"

namespace {

using runout::ConfigError;
using runout::core::OptionSet;
using runout::core::OptionType;
using nlohmann::json;

OptionSet example_options() {
  OptionSet options("example");
  options.add("output", OptionType::path, "where").set_required();
  options.add("tolerance_m", OptionType::number, "tol").set_default(0.5).set_minimum(0.0, true);
  options.add("count", OptionType::integer, "n").set_default(3).set_minimum(1).set_maximum(10);
  options.add("method", OptionType::string, "m").set_default("greedy").set_choices({"greedy", "uniform"});
  options.add("verbose", OptionType::boolean, "v").set_default(false);
  return options;
}

std::string message_of(const OptionSet& options, const json& config) {
  try {
    options.validate(config, "scene.json");
  } catch (const ConfigError& error) {
    return error.what();
  }
  return "";
}

TEST(OptionSet, FillsDefaultsAndKeepsGivenValues) {
  const json result = example_options().validate({{"output", "out"}, {"count", 7}}, "scene.json");
  EXPECT_EQ(result.at("output"), "out");
  EXPECT_EQ(result.at("count"), 7);
  EXPECT_DOUBLE_EQ(result.at("tolerance_m").get<double>(), 0.5);
  EXPECT_EQ(result.at("method"), "greedy");
  EXPECT_EQ(result.at("verbose"), false);
}

TEST(OptionSet, MissingRequiredKeyNamesSourceAndPointer) {
  EXPECT_EQ(message_of(example_options(), json::object()), "scene.json: example: /output: required option is missing");
}

TEST(OptionSet, UnknownKeyIsAnErrorListingKnownKeys) {
  const std::string message = message_of(example_options(), {{"output", "o"}, {"tolerence_m", 1.0}});
  EXPECT_NE(message.find("/tolerence_m: unknown option"), std::string::npos) << message;
  EXPECT_NE(message.find("tolerance_m"), std::string::npos) << message;
}

TEST(OptionSet, OutOfRangeValuesAreErrors) {
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"tolerance_m", 0.0}}).find("/tolerance_m: must be > 0"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"tolerance_m", -2.0}}).find("/tolerance_m: must be > 0"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"count", 11}}).find("/count: must be >= 1 and <= 10"), std::string::npos);
}

TEST(OptionSet, WrongTypesAreErrors) {
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"count", 1.5}}).find("/count: must be of type integer"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"tolerance_m", "0.5"}}).find("/tolerance_m: must be of type number"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", 3}}).find("/output: must be of type string"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", ""}}).find("/output: must name a file"), std::string::npos);
  EXPECT_NE(message_of(example_options(), {{"output", "o"}, {"method", "best"}}).find("'best' is not one of greedy, uniform"), std::string::npos);
  EXPECT_NE(message_of(example_options(), json::array()).find("must be a JSON object"), std::string::npos);
}

TEST(OptionSet, ParsesCommandLineTextStrictly) {
  const OptionSet options = example_options();
  EXPECT_DOUBLE_EQ(options.parse_text(*options.find("tolerance_m"), "0.25").get<double>(), 0.25);
  EXPECT_EQ(options.parse_text(*options.find("count"), "4").get<long long>(), 4);
  EXPECT_EQ(options.parse_text(*options.find("verbose"), "true").get<bool>(), true);
  EXPECT_THROW(options.parse_text(*options.find("tolerance_m"), "0.25m"), ConfigError);
  EXPECT_THROW(options.parse_text(*options.find("tolerance_m"), "nan"), ConfigError);
  EXPECT_THROW(options.parse_text(*options.find("count"), "4.0"), ConfigError);
  EXPECT_THROW(options.parse_text(*options.find("verbose"), "maybe"), ConfigError);
}

TEST(OptionSet, SchemaMirrorsTheDeclarations) {
  const json schema = example_options().json_schema();
  EXPECT_EQ(schema.at("additionalProperties"), false);
  EXPECT_EQ(schema.at("required"), json::array({"output"}));
  EXPECT_EQ(schema.at("properties").at("tolerance_m").at("exclusiveMinimum"), 0.0);
  EXPECT_EQ(schema.at("properties").at("count").at("maximum"), 10.0);
  EXPECT_EQ(schema.at("properties").at("method").at("enum"), json::array({"greedy", "uniform"}));
}

TEST(OptionSet, DeclaringTwiceIsAProgrammingError) {
  OptionSet options("example");
  options.add("a", OptionType::number, "");
  EXPECT_THROW(options.add("a", OptionType::number, ""), std::logic_error);
}

}  // namespace
