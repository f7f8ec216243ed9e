// Gain export: the best gains of a campaign in the formats a runtime controller loads
// (DESIGN.md: JSON, ROS 2 parameter YAML, a C header for firmware; plus CSV for spreadsheets).
// The formats are specified in docs/results.md ("Gain files").
//
// Flow: load_campaign() -> gain_set_from_record() -> GainSet -> render_gains(format).
// Thread safety: pure functions of their arguments.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "controllers/gain_file.hpp"

namespace results {

/// The gain file types live with their parser in the controllers layer (gain_file.hpp), so that
/// the runtime library and results/ share one parser.
inline constexpr int kGainFileSchemaVersion = controllers::kGainFileSchemaVersion;
using ParamEntry = controllers::GainParameter;
using RbfChannel = controllers::GainRbfChannel;
/// Everything a gain file holds (controllers::GainFile). Build it with gain_set_from_record()
/// or by hand.
using GainSet = controllers::GainFile;

/// Gain set of one run of a campaign record (docs/results.md "Record layout"): optimizer
/// empty -> the best run by tuning cost (best_run_index); optimizer given and seed empty ->
/// that optimizer's best run; both -> that run. Parameter values come from the run's
/// "best_values" in the order of /controller/parameters (names, units, descriptions), the
/// tuned flags from "best_tuned"; RBF constants from "best_rbf", or, when that is empty and
/// /controller/rbf_options/enabled, the default network (centres uniform on
/// [-centre_span, centre_span], widths = width, zero weights). The fractional settings are
/// /controller/fractional with alpha replaced by the parameter "alpha" if there is one; they
/// are included only when the controller has a parameter named "alpha". `run_folder` is
/// recorded in the provenance. The structure settings are /controller/settings (job format;
/// {} when absent). Throws std::invalid_argument naming the missing or malformed
/// field (as a JSON pointer) or the run that does not exist.
GainSet gain_set_from_record(const nlohmann::json& record, const std::string& optimizer = "",
                             std::optional<std::uint64_t> seed = std::nullopt,
                             const std::string& run_folder = "");

/// JSON gain file value (schema_version 1).
nlohmann::json gain_json(const GainSet& gains);
/// Parses a JSON gain file back: controllers::parse_gain_file. Throws std::invalid_argument
/// naming the field (pointer).
GainSet parse_gain_json(const nlohmann::json& file);

/// ROS 2 parameter file: "<node_name>:\n  ros__parameters:\n    name: value". Doubles are
/// canonical floats (canonical_float), integers stay integers, arrays are "[a, b]", RBF centres
/// are flattened row-major (inputs x hidden) with "inputs" and "hidden" beside them.
/// node_name: empty = the controller type; otherwise a ROS name ([A-Za-z_][A-Za-z0-9_/]*) or
/// "/**". Throws std::invalid_argument for a bad node name or a non-finite value.
std::string ros2_yaml(const GainSet& gains, const std::string& node_name = "");

/// Options of the C header: `prefix` names the symbols and the include guard (empty = the
/// controller type; else a C identifier, [A-Za-z_][A-Za-z0-9_]*), so that two gain sets can
/// share a translation unit; `float_constants` writes `float` constants (each value rounded to
/// the nearest float, with an `f` suffix) for firmware without double arithmetic.
struct HeaderOptions {
  std::string prefix;
  bool float_constants = false;
};

/// C header (C99 and C++), no dependencies: include guard TUNER_GAINS_<PREFIX>_H, a comment
/// "generated from <run folder> by tuner <version>, job hash <hash>", `static const double
/// <prefix>_<name>` per parameter, `<prefix>_control_period`, the fractional settings
/// `<prefix>_fractional_<field>` and per channel `<prefix>_rbf_<channel>_{centres,widths,
/// weights}` arrays (centres row-major inputs x hidden); `float` instead of `double` with
/// options.float_constants. Throws std::invalid_argument for non-finite values and for a prefix
/// that is not a C identifier.
std::string c_header(const GainSet& gains, const HeaderOptions& options = {});

/// CSV "name,value,unit" (one row per parameter; values in shortest round-trip form).
std::string gain_csv(const GainSet& gains);

enum class GainFormat { kJson, kRos2, kHeader, kCsv };
/// "json" | "ros2" (alias "yaml") | "header" (alias "c") | "csv"; throws std::invalid_argument
/// listing the names.
GainFormat gain_format_from_string(const std::string& name);
/// File name in a run folder: gains.json, gains.yaml, gains.h, gains.csv.
std::string gain_file_name(GainFormat format);
/// The file content in `format` (node_name is used by kRos2 only, header by kHeader only).
std::string render_gains(const GainSet& gains, GainFormat format, const std::string& node_name = "",
                         const HeaderOptions& header = {});

}  // namespace results
