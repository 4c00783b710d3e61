#pragma once
/// \file
/// Declared options of a stage: each has a name, a type, a description, a default (or none)
/// and bounds. A stage's JSON configuration is checked against its declarations before any
/// work starts: an unknown key, a wrong type or a value out of bounds is a ConfigError that
/// names the configuration source and the JSON pointer of the offending key. The same
/// declarations generate the command-line flags, the JSON Schema and the docs' option tables,
/// so none of these is written by hand.

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace runout::core {

/// The description of every stage's `vtk_frame` option (io::VtkFrame), written once.
inline constexpr const char* kVtkFrameDescription =
    "Coordinates of the VTK files for ParaView: local (world minus the scene's origin, origin_m in their field data: "
    "ParaView renders in single precision) or world (the CRS's own, to overlay other georeferenced data)";

/// JSON type an option takes. `path` is a string naming a file or folder; `array` and
/// `object` are structured values (walls, material tables) whose contents the owning stage
/// checks itself, naming the JSON pointer of a bad entry.
enum class OptionType { boolean, integer, number, string, path, array, object };

/// One declared option. Built with chained setters:
/// `options.add("tolerance_m", OptionType::number, "...").set_default(0.5).set_minimum(0, true)`.
struct OptionSpec {
  std::string name;
  OptionType type = OptionType::string;
  std::string description;
  nlohmann::json default_value;  ///< null: no default (the option is optional or required)
  bool required = false;
  std::optional<double> minimum;  ///< numeric lower bound
  bool minimum_exclusive = false;
  std::optional<double> maximum;  ///< numeric upper bound
  bool maximum_exclusive = false;
  std::vector<std::string> choices;  ///< allowed values of a string option; empty = any

  OptionSpec& set_default(nlohmann::json value) { default_value = std::move(value); return *this; }
  OptionSpec& set_required() { required = true; return *this; }
  OptionSpec& set_minimum(double value, bool exclusive = false) {
    minimum = value;
    minimum_exclusive = exclusive;
    return *this;
  }
  OptionSpec& set_maximum(double value, bool exclusive = false) {
    maximum = value;
    maximum_exclusive = exclusive;
    return *this;
  }
  OptionSpec& set_choices(std::vector<std::string> values) { choices = std::move(values); return *this; }
};

/// Name of an OptionType as JSON Schema spells it ("boolean", "integer", "number", "string", "array", "object").
const char* json_type_name(OptionType type);

/// The declared options of one stage.
class OptionSet {
 public:
  /// \param[in] owner stage name used in error messages, e.g. "terrain".
  explicit OptionSet(std::string owner) : owner_(std::move(owner)) {}

  /// Declares an option. \throws std::logic_error if `name` is declared twice.
  OptionSpec& add(std::string name, OptionType type, std::string description);

  /// Marks `name` as an option no longer declared: a configuration that gives it is refused
  /// with `replacement` (what to give instead) rather than "unknown option".
  void retire(std::string name, std::string replacement);
  /// What to give instead of the retired option `name`, or nullptr if it is not retired.
  const std::string* retirement(std::string_view name) const;

  /// Checks `config` (a JSON object) against the declarations and returns it with defaults
  /// filled in. \param[in] source where the configuration came from, for messages (a file
  /// name or "command line"). \throws ConfigError naming `source` and the key.
  nlohmann::json validate(const nlohmann::json& config, std::string_view source) const;

  /// Converts a command-line text to the option's JSON type. \param[in] given_as how the user
  /// gave it, for the message ("--tolerance-m", "--set tolerance_m").
  /// \throws ConfigError if the text is not a value of that type.
  nlohmann::json parse_text(const OptionSpec& spec, std::string_view text, std::string_view given_as) const;

  /// JSON Schema (draft 2020-12) of the configuration object.
  nlohmann::json json_schema() const;

  const std::vector<OptionSpec>& specs() const { return specs_; }
  const std::string& owner() const { return owner_; }

  /// The declaration named `name`, or nullptr.
  const OptionSpec* find(std::string_view name) const;

 private:
  std::string owner_;
  std::vector<OptionSpec> specs_;
  std::vector<std::pair<std::string, std::string>> retired_;  ///< name, what to give instead
};

/// Checks that `entry` (an item of a structured option: a material, a wall) is a JSON object
/// with only `allowed` keys. \throws ConfigError "WHERE: must be an object" or
/// "WHERE/KEY: unknown key (known: ...)".
void check_object_keys(const nlohmann::json& entry, const std::vector<std::string>& allowed, const std::string& where);

/// The string value of `key` in a validated configuration, or nothing if absent.
inline std::optional<std::string> optional_text(const nlohmann::json& config, const char* key) {
  if (!config.contains(key)) return std::nullopt;
  return config.at(key).get<std::string>();
}

}  // namespace runout::core
