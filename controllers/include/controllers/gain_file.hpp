// The JSON gain file (schema_version 1, docs/results.md "Gain files"): its in-memory value and
// the one parser of it. results/ writes the file (results::gain_json) and reads it back with
// parse_gain_file(); the runtime library (runtime.hpp) turns it into a ready-to-step controller.
//
// Also here, because the gain file embeds them: the parser of the controller's structure
// settings in the job format (docs/jobs.md "/controller/settings"; jobs/ forwards to it) and
// the fractional-operator block ("fractional") with its writer.
//
// Errors: every parser throws std::invalid_argument("<JSON pointer>: <rule>"), e.g.
// "/parameters/1/value: must be a finite number, got \"x\"". Non-finite numbers (a JSON value
// built in memory, or an overflowing literal such as 1e999) are rejected.
// Thread safety: pure functions of their arguments.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "controllers/controller.hpp"
#include "controllers/fractional.hpp"
#include "plant/model.hpp"

namespace controllers {

/// Version of the JSON gain file ("schema_version"). Version 3 files carry every structure
/// setting and the nominal plant the gains were tuned on (its description and hash). Version 2
/// files (read as well) carry no plant, so a loader cannot check it; version 1 files carry the
/// settings as the job wrote them, which are completed with the defaults of version 1
/// (settings_of_version_1()).
inline constexpr int kGainFileSchemaVersion = 3;

/// The settings of a schema_version 1 gain file or record completed with the defaults that
/// version was written with, where they differ from today's: no FOSMC integral action, an RBF
/// network of s (sliding_variable) with leakage 0, weight_norm_bound 50 and output_scale 100,
/// and the AUKF-NMPC base acceleration bounds 3 m/s^2 and 20 rad/s^2. Fields given win.
nlohmann::json settings_of_version_1(const nlohmann::json& settings);

/// One controller parameter with its tuned (or fixed) value.
struct GainParameter {
  std::string name;  ///< snake_case, as in ParamInfo
  double value = 0.0;
  std::string unit;  ///< e.g. "1/s^(2-alpha)", "-"
  std::string description;
  bool tuned = false;  ///< searched by the optimizer (else kept at its job value)
};

/// RBF network constants of one channel (RbfParams).
struct GainRbfChannel {
  std::string channel;  ///< "wheel_r", "wheel_l", "joint_1", ... (channel_names())
  /// inputs x hidden: centres[i][j] = input i of centre j.
  std::vector<std::vector<double>> centres;
  std::vector<double> widths;   ///< hidden, > 0
  std::vector<double> weights;  ///< hidden, initial output weights
  int inputs() const { return static_cast<int>(centres.size()); }
  int hidden() const { return static_cast<int>(widths.size()); }
};

/// Everything a gain file holds. Plain value.
struct GainFile {
  std::string controller_type;            ///< e.g. "fosmc"
  double control_period = 0.0;            ///< s
  std::vector<GainParameter> parameters;  ///< every parameter, in the controller's order
  std::vector<GainRbfChannel> rbf;        ///< one per channel, or empty (no fitted network)
  /// Fractional operator at the control period (fractional_settings_json()), or null when the
  /// controller has no fractional term.
  nlohmann::json fractional;
  /// Structure settings in the job format (docs/jobs.md "/controller/settings"); an empty
  /// object means every default. Files written before this field existed omit it.
  nlohmann::json settings = nlohmann::json::object();
  /// The nominal plant the gains were tuned on, in the job format with every field explicit
  /// (plant::description_to_json), or null (files of schema_version 1 and 2).
  nlohmann::json plant;
  /// plant::description_hash of `plant` (16 hex digits), empty when `plant` is null.
  std::string plant_hash;
  /// {tool_version, job_hash, run_folder, optimizer, seed, tuning_cost, validation_cost,
  /// host, finished_utc, command}.
  nlohmann::json provenance = nlohmann::json::object();
};

/// Parses a JSON gain file: schema_version 1, 2 or 3, required controller_type (string),
/// control_period (finite, > 0) and parameters ([{name, value}, ...], finite values, unique
/// names); optional rbf (channels with matching sizes, finite centres, finite widths > 0,
/// finite weights), fractional (object or null), settings (object), provenance (object).
/// Version 3 also requires plant (a valid plant description, docs/plant.md) and plant_hash,
/// which must equal plant::description_hash of that plant (a file edited by hand in one place
/// but not the other is refused: "/plant_hash: ...").
/// Does not check the file against a controller (RuntimeController does). Throws
/// std::invalid_argument naming the field by its JSON pointer.
GainFile parse_gain_file(const nlohmann::json& file);

/// One RBF channel object {centres, widths, weights} (extra keys ignored) at `pointer`, named
/// `channel`. Throws std::invalid_argument naming the field.
GainRbfChannel parse_gain_rbf_channel(const nlohmann::json& j, const std::string& channel,
                                      const std::string& pointer);

/// How a loader treats a nominal model that differs from the plant a gain file was tuned on.
enum class PlantCheck {
  kRequireSame,  ///< refuse (std::invalid_argument "/plant: ...", naming the first difference)
  kAllowOther    ///< accept: the user deploys the gains on another plant on purpose
};

/// The plant a gain file of schema_version 3 was tuned on. Throws std::invalid_argument
/// ("/plant: missing ...") for files without one (schema_version 1 and 2).
plant::ModelDescription gain_file_plant(const GainFile& file);

/// Checks `nominal` against the plant of `file`: nothing to check for files without one; with
/// kRequireSame a different description throws std::invalid_argument("/plant: the gains were
/// tuned on plant H1, the nominal model given is H2: first difference at /plant/<field> (<file
/// value> in the file, <given value> given)").
void check_gain_file_plant(const GainFile& file, const plant::Model& nominal,
                           PlantCheck check = PlantCheck::kRequireSame);

/// Names of the channels of a nominal model: wheel_r, wheel_l (mobile), joint_1 .. joint_n.
std::vector<std::string> channel_names(const plant::Model& nominal);

/// The "fractional" block of a gain file and of a campaign record: {method
/// ("grunwald_letnikov" | "oustaloup" | "sum_of_exponentials"), alpha, h, memory_length,
/// max_samples, caputo, omega_low, omega_high, oustaloup_order, prewarp_frequency,
/// soe_tolerance}.
nlohmann::json fractional_settings_json(const FractionalSettings& f);
/// Inverse of fractional_settings_json(): every field required and of the right type, then
/// FractionalSettings::IsValid() of the operator's own fields (alpha and caputo are templates
/// that each fractional term replaces, so any number is accepted there). Throws
/// std::invalid_argument naming the field.
FractionalSettings parse_fractional_settings(const nlohmann::json& f, const std::string& pointer);

/// Structure settings from a settings object of the job format (docs/jobs.md
/// "/controller/settings"; null or {} = every default), control_period in s. Strict: unknown
/// fields, wrong types and unknown names throw std::invalid_argument("<pointer>/<field>: ...");
/// the ranges are checked by ControllerSettings::IsValid (by make_controller).
ControllerSettings parse_controller_settings(const nlohmann::json& settings, double control_period,
                                             const std::string& pointer = "");

/// Every field of `s` in the job format (the inverse of parse_controller_settings(): parsing
/// the result with s.control_period gives `s` back), so that a record or gain file does not
/// depend on this version's defaults. Fuzzy rule tables and the constant torque only when set.
nlohmann::json controller_settings_json(const ControllerSettings& s);

}  // namespace controllers
