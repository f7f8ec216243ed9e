// Runtime gain library: a gain file (gain_file.hpp, docs/results.md "Gain files") turned into a
// ready-to-step controller for a robot's control loop (docs/controllers.md "Runtime library").
//
//   auto rt = controllers::RuntimeController::from_file("gains.json");  // on the file's plant
//   rt.reset(measurement);                                               // before the loop
//   every control period: const plant::VecV& tau = rt.step(measurement, reference);
//
// The nominal plant: a gain file (schema_version 3) carries the plant it was tuned on; loading
// without a model builds that plant, loading with one checks that it is the same plant (its
// description_hash) and refuses another ("/plant: ... first difference at /plant/...") unless
// PlantCheck::kAllowOther is given. Files of schema_version 1 and 2 carry no plant: they need
// the model and cannot be checked.
//
// Loading builds the controller named by controller_type with the file's structure settings
// (job format), its fractional-operator block (at the control period) and control period;
// every parameter is matched BY NAME (the file must give each parameter of the controller
// exactly once); the RBF channels become the networks' initial weights (an empty "rbf" means
// the controller's default network). Every mismatch throws std::invalid_argument naming the
// field by its JSON pointer: unknown controller (/controller_type), missing or unknown
// parameter (/parameters), value out of the admissible range (/parameters/i/value), wrong
// number of RBF channels or sizes (/rbf/c/...), non-finite numbers, wrong schema_version.
//
// Precision: GainPrecision::kFloat32 rounds every parameter value and RBF constant to the
// nearest float (what a firmware header with `float` constants carries) before building the
// controller; the control period and the structure settings stay double, and so does the
// controller arithmetic. docs/controllers.md gives the measured effect on the metrics.
//
// Units: SI (m, rad, s, N m). Sizes: Measurement q = nominal.nq(), eta = nominal.nv(); Reference
// arm vectors = nominal.num_links(); torques = nominal.nv() (wheel R, wheel L, joints), before
// the actuator saturation.
// Allocation: loading and reset() allocate (they build the controller state); step() never
// allocates (tests/controllers/runtime_test.cpp counts operator new).
// Thread safety: a RuntimeController is one controller instance for one loop: step() and reset()
// must not run concurrently on the same object; distinct objects are independent.
#pragma once

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "controllers/controller.hpp"
#include "controllers/gain_file.hpp"
#include "plant/model.hpp"
#include "plant/reference.hpp"

namespace controllers {

enum class GainPrecision {
  kDouble,  ///< the file's numbers as written (shortest round-trip doubles)
  kFloat32  ///< parameters and RBF constants rounded to float (firmware header)
};

/// What the robot measures at one control step.
struct Measurement {
  double t = 0.0;   ///< s, time of the sample
  plant::VecQ q;    ///< nq: x (m), y (m), phi (rad), wheel angles (rad), joint angles (rad)
  plant::VecV eta;  ///< nv: wheel rates, joint rates (rad/s)
  /// Zero-filled measurement of the right sizes for `nominal`.
  static Measurement zeros(const plant::Model& nominal);
};

/// What the robot should do at the sample time.
struct Reference {
  plant::BaseReferenceSample base{};   ///< base reference at t (ignored for a fixed base)
  plant::VecV arm_q, arm_qd, arm_qdd;  ///< num_links each: joint angle (rad), rate, acceleration
  /// Zero-filled reference of the right sizes for `nominal`.
  static Reference zeros(const plant::Model& nominal);
};

class RuntimeController {
 public:
  /// Builds the controller of `file` on `nominal` (the nominal plant the gains were tuned with;
  /// checked against the file's plant as `plant_check` says). Throws std::invalid_argument
  /// naming the field (see the file comment).
  RuntimeController(const GainFile& file, const plant::Model& nominal,
                    GainPrecision precision = GainPrecision::kDouble,
                    PlantCheck plant_check = PlantCheck::kRequireSame);
  /// Builds the controller of `file` on the plant the file carries (gain_file_plant()).
  explicit RuntimeController(const GainFile& file,
                             GainPrecision precision = GainPrecision::kDouble);
  /// parse_gain_file(file) then the constructor.
  static RuntimeController from_json(const nlohmann::json& file, const plant::Model& nominal,
                                     GainPrecision precision = GainPrecision::kDouble,
                                     PlantCheck plant_check = PlantCheck::kRequireSame);
  static RuntimeController from_json(const nlohmann::json& file,
                                     GainPrecision precision = GainPrecision::kDouble);
  /// Reads and parses `path`; errors are prefixed with the path ("gains.json: /parameters: ...").
  static RuntimeController from_file(const std::filesystem::path& path, const plant::Model& nominal,
                                     GainPrecision precision = GainPrecision::kDouble,
                                     PlantCheck plant_check = PlantCheck::kRequireSame);
  static RuntimeController from_file(const std::filesystem::path& path,
                                     GainPrecision precision = GainPrecision::kDouble);

  RuntimeController(RuntimeController&&) noexcept;
  RuntimeController& operator=(RuntimeController&&) noexcept;
  ~RuntimeController();

  /// Starts a new motion: fresh controller memory (fractional histories, adapted RBF weights,
  /// outer-loop wheel references). `initial` is checked (sizes, finite values); the wheel
  /// references start at the wheel angles of the first step()'s measurement. Allocates.
  void reset(const Measurement& initial);

  /// One control step at t = measurement.t (call it every control_period() seconds after
  /// reset()): the torques to apply (nv, N m, before saturation), valid until the next call.
  /// Throws std::invalid_argument for wrong sizes. No allocation.
  const plant::VecV& step(const Measurement& measurement, const Reference& reference);

  double control_period() const { return controller_->settings().control_period; }
  const Controller& controller() const { return *controller_; }
  /// The parameters the controller runs with (after the float32 rounding, if requested).
  const Params& params() const { return params_; }
  /// Diagnostics of the last step (errors, sliding variables, compensation, ...).
  const ControllerState& state() const { return *state_; }
  long steps() const { return state_->steps; }

 private:
  std::unique_ptr<Controller> controller_;
  Params params_;
  std::unique_ptr<ControllerState> state_;
  ControlInput input_;
  plant::VecV tau_;
};

/// The controller parameters a gain file holds for `controller`: values matched by name, RBF
/// channels converted (rounded to float for kFloat32). Throws std::invalid_argument naming the
/// field (/parameters, /parameters/i/value, /rbf/...). Used by RuntimeController and by the
/// tuner's re-simulation of gain files.
Params params_from_gain_file(const GainFile& file, const Controller& controller,
                             GainPrecision precision = GainPrecision::kDouble);

/// The controller a gain file describes on `nominal` (type, settings, fractional block, control
/// period), after check_gain_file_plant(file, nominal, plant_check). Throws
/// std::invalid_argument naming the field (/plant, /controller_type, /settings/...,
/// /fractional/...).
std::unique_ptr<Controller> controller_from_gain_file(
    const GainFile& file, const plant::Model& nominal,
    PlantCheck plant_check = PlantCheck::kRequireSame);

}  // namespace controllers
