// Typed view of a job file (format version 1): plain structs mirroring the format with every
// default filled in (docs/jobs.md lists each field with unit, default and rule).
//
// parse() validates first (jobs/validate.hpp) and throws JobError with every problem; a JobSpec
// returned by parse() is always valid. resolved_json() writes the job back with every field
// explicit ("as resolved with defaults"); parse(resolved_json(spec)) gives back the same spec,
// and job_hash() identifies a resolved job (hex of a 64-bit FNV-1a hash of the canonical dump:
// sorted keys, no whitespace).
//
// Units: SI (m, s, rad, kg, N, N m). Thread safety: plain values.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "controllers/controller.hpp"
#include "jobs/validate.hpp"
#include "plant/actuation.hpp"
#include "plant/disturbance.hpp"
#include "plant/integrator.hpp"
#include "plant/model.hpp"
#include "plant/reference.hpp"

namespace jobs {

/// Job format version implemented here.
inline constexpr int kJobFormatVersion = 1;

/// One controller parameter as resolved: the controller's description with the job's
/// overrides applied. `tuned` parameters are searched within [lower, upper] starting from
/// `value`; the others keep `value`.
struct ParameterSpec {
  std::string name;
  std::string unit;
  double value = 0.0;
  double lower = 0.0;
  double upper = 0.0;
  bool log_scale = false;
  bool tuned = false;
};

/// A controller: type, structure settings (passed through as JSON; see controller_settings())
/// and every parameter of the type in the controller's order.
struct ControllerSpec {
  std::string type = "fosmc";
  nlohmann::json settings = nlohmann::json::object();
  std::vector<ParameterSpec> parameters;
  /// Names of the tuned parameters in the controller's order (the search-space order).
  std::vector<std::string> tune() const;
  /// Values of every parameter (controllers::Params::values order).
  std::vector<double> values() const;
};

/// Reference trajectories.
struct ReferenceSpec {
  plant::BaseReference base{};  ///< speed 0.5 m/s, straight along x by default
  plant::ArmTask arm{};
  std::vector<double> arm_initial_guess;  ///< rad, one per joint; empty = zero configuration
};

/// Model mismatch of the true plant (factors, -).
struct Variations {
  double mass_scale = 1.0;
  double inertia_scale = 1.0;
  double friction_scale = 1.0;
  double traction_scale = 1.0;  ///< factor on the plant's traction_coefficient (mu)
};

struct ScenarioSpec {
  std::string name;
  plant::Environment environment{};  ///< wind, surface map, end-effector force
  bool has_payload = false;
  plant::Payload payload{};  ///< when has_payload (mass default 0.3 kg)
  plant::SensorNoise sensor_noise{};
  /// The job's actuation / sensing with this scenario's own fields applied over them.
  plant::Actuation actuation{};
  plant::Sensing sensing{};
  Variations variations{};
  /// Seed of the noise / gust streams; empty = derived from the job seed and scenario index.
  std::optional<std::uint64_t> seed;
  /// Noise draws per evaluation (>= 1): the engine runs the scenario `draws` times with
  /// independent streams, each of weight 1 / draws (tuner::Scenario::weight), named name,
  /// name#2, ..., name#draws.
  int draws = 1;
};

struct ObjectiveTerm {
  std::string metric;  ///< a name of tuner::metric_registry()
  double weight = 1.0;
  /// Normalisation floor in the metric's unit; NaN: the family default (tuner::term_floor()).
  double floor = std::numeric_limits<double>::quiet_NaN();
};

struct Penalty {
  double threshold = 0.0;
  double weight = 0.0;  ///< 0 = off
};

/// Family floors of the normalisation (tuner::NormalisationFloors), physical units.
struct Floors {
  double length = 1e-4;    ///< m
  double angle = 1e-4;     ///< rad
  double time = 1e-3;      ///< s
  double torque = 1e-2;    ///< N m
  double percent = 0.1;    ///< %
  double fraction = 1e-3;  ///< -
};

struct ObjectiveSpec {
  enum class Normalise { kReferenceController, kNone };
  enum class Aggregation { kMean, kWorst, kCvar };
  std::vector<ObjectiveTerm> terms;  ///< default joint_rmse + lateral_rmse, weight 1 each
  Normalise normalise = Normalise::kReferenceController;
  ControllerSpec reference_controller;  ///< default "pid"; every parameter fixed (tuned false)
  Aggregation aggregation = Aggregation::kMean;
  double cvar_level = 0.8;
  Penalty chattering{};           ///< off by default
  Penalty saturation{0.02, 1.0};  ///< on by default: 2 % of the time at a limit
  Penalty reversal{0.1, 1.0};     ///< on by default: 10 % of the steps reverse the torque
  Floors floors{};
  double failure_penalty = 100.0;
};

/// One optimizer: typed common fields plus every option of its type (defaults filled) as JSON
/// (the keys of the job format, e.g. "c1", "velocity_clamp", "xtol_rel", "batch").
struct OptimizerSpec {
  /// "pso", "nlopt", "ssa", "random", or pagmo2's "cmaes", "xnes", "sade", "pagmo_pso"
  std::string type;
  std::string name;    ///< unique label; default algorithm (nlopt) or type
  int population = 0;  ///< pso / ssa / pagmo population, random batch; 0 for nlopt
  int iterations = 0;  ///< pso / ssa; pagmo types when given (0: the budget decides); 0 otherwise
  std::string algorithm;  ///< nlopt only
  nlohmann::json options = nlohmann::json::object();
};

struct Budget {
  std::int64_t evaluations = 20000;   ///< per optimizer run (seed Table 1: 100 x 200)
  std::optional<double> wall_time_s;  ///< s, per optimizer run
};

struct EarlyStop {
  double max_base_error = 2.0;       ///< m
  double max_joint_error = 3.0;      ///< rad
  double max_velocity = 200.0;       ///< rad/s
  double max_saturation_time = 0.5;  ///< s
};

struct SimulationSpec {
  double dt = 1e-3;              ///< s
  double control_period = 1e-3;  ///< s, integer multiple of dt
  double duration = 2.0;         ///< s
  plant::Integrator integrator = plant::Integrator::kRk4;
  double velocity_filter_hz = 0.0;  ///< Hz, shared velocity filter (0 = off)
  double pose_filter_hz = 0.0;      ///< Hz, shared base-pose estimator (0 = off)
  EarlyStop early_stop{};
  /// Plant steps per control update (control_period / dt, rounded).
  int substeps() const;
};

struct RbfFitSpec {
  enum class Mode { kNone, kFinal, kEveryEvaluation };
  Mode mode = Mode::kNone;
  std::string loss = "squared";  ///< squared, huber, cauchy, soft_l_one
  double loss_scale = 1.0;       ///< N m
  bool fit_centres = false;
  bool fit_widths = false;
  double l2 = 0.0;
};

struct OutputsSpec {
  std::string dir = "runs";
  std::vector<std::string> gain_formats{"json", "ros2", "header"};
  bool report = true;
  bool trace = false;
};

/// Resource caps (docs/jobs.md "limits"): what the job may use, checked against its estimate
/// at validation and against the process at run time.
struct LimitsSpec {
  std::int64_t memory_mib = 4096;  ///< peak memory, MiB (a parsed job: default_memory_limit_mib())
  double plant_steps = 1e11;       ///< plant integration steps in all
};

/// The default of /limits/memory_mib: half of this machine's physical memory, at least 4096
/// MiB (the rollouts in flight grow with the cores, and machines with more cores have more
/// memory).
std::int64_t default_memory_limit_mib();

struct JobSpec {
  std::string name = "job";
  std::string description;
  plant::ModelDescription plant{};  ///< from plant::description_from_json
  ReferenceSpec reference{};
  ControllerSpec controller{};
  /// Drives and sensors of every scenario (a scenario may change any field); ideal by default.
  plant::Actuation actuation{};
  plant::Sensing sensing{};
  std::vector<ScenarioSpec> scenarios;             ///< default one "nominal"
  std::vector<ScenarioSpec> validation_scenarios;  ///< default none
  ObjectiveSpec objective{};
  std::vector<OptimizerSpec> optimizers;  ///< default one PSO
  Budget budget{};
  std::vector<std::uint64_t> seeds{1};
  SimulationSpec simulation{};
  RbfFitSpec rbf_fit{};
  int threads = 0;  ///< 0 = all cores
  LimitsSpec limits{};
  OutputsSpec outputs{};
};

/// Validates and converts. Throws JobError (every issue) when validate() finds problems.
JobSpec parse(const nlohmann::json& job, const std::string& file = "");

/// The job with every field explicit (optional fields without a value are omitted:
/// reference.base.length, budget.wall_time_s, scenario seed, arm initial_guess when empty).
/// It validates, and parse() of it gives the same JobSpec.
nlohmann::json resolved_json(const JobSpec& spec);

/// 16 lowercase hex digits: FNV-1a 64 of resolved_json(spec).dump().
std::string job_hash(const JobSpec& spec);

/// The controller's structure settings from a settings object of the job format
/// (schema definition "settings"); control_period in s: controllers::parse_controller_settings
/// (the parser gain files use too). Throws std::invalid_argument naming the field for input that
/// the schema would reject.
controllers::ControllerSettings controller_settings(const nlohmann::json& settings,
                                                    double control_period);

/// Parameter description of a controller type on a model with the given settings (builds the
/// controller once). Throws std::invalid_argument (unknown type, invalid settings).
std::vector<controllers::ParamInfo> parameter_infos(const std::string& type,
                                                    const plant::Model& nominal,
                                                    const controllers::ControllerSettings& s);

}  // namespace jobs
