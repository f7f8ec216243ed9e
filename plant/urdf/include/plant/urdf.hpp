// Building a plant description from a URDF file (read with urdfdom, Debian's liburdfdom-dev).
//
// What is read (docs/plant.md, "Bring your own robot"):
//   - the arm: the chain of joints from `base_link` down to `tip_link`. Revolute and continuous
//     joints become revolute joints, prismatic joints prismatic ones (general joint frames:
//     the URDF joint's origin and axis, the child link's frame); fixed joints on the chain are
//     merged exactly into the neighbouring frames; the last link's frame is the tip link's.
//     Masses, centres of mass and full inertia tensors from <inertial> (links hanging off the
//     chain by fixed joints are merged rigidly into their parent); <limit effort> is the torque
//     (force) limit, <dynamics damping> the viscous and <dynamics friction> the Coulomb friction.
//   - the base, when wheel joints are named: the two drive wheels (revolute or continuous
//     joints with axes along the root link's y), their radius from their collision (else
//     visual) cylinder or sphere unless given, the half track from their positions unless
//     given, their mass and inertias; the chassis is every other link, merged rigidly. The base
//     frame B is the root link's frame moved to the midpoint of the wheel centres.
//   - without wheels, a fixed base: the world is the root link's frame.
// Moving joints that are neither on the arm's chain nor drive wheels (casters, grippers) are
// held at their zero position and their links merged rigidly into their parents.
// What the plant cannot represent (floating or planar joints on the chain or between the root
// and the arm, more than kMaxArmLinks moving joints, wheels off the base's y axis, a chassis
// centre of mass off the x_B axis, wheels that differ) is reported as a ModelIssue naming the
// joint or link. Thread safety: a pure function (urdfdom keeps no state between calls).
// The library (tuner::plant_urdf) is separate from the plant so that the runtime library keeps
// its Eigen and nlohmann-json dependencies only.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "plant/model.hpp"

namespace plant {

/// The `urdf` field of a plant section.
struct UrdfSource {
  std::string file;       ///< Path of the URDF file (relative paths: see description_from_urdf).
  std::string base_link;  ///< First link of the arm's chain (the mount). Default: root link.
  std::string tip_link;   ///< Last link of the arm's chain (the end effector). Required.
  std::string right_wheel_joint;  ///< Drive wheel joints: both or neither (fixed base).
  std::string left_wheel_joint;
  std::optional<double> wheel_radius;  ///< m; default: from the wheel link's geometry.
  std::optional<double> half_track;    ///< m; default: half the distance between the wheels.
  /// Reflected rotor inertia per arm joint name (kg m^2, or kg for a prismatic joint): what a
  /// URDF has no field for (Link::armature).
  std::map<std::string, double> armature;
};

/// The description a URDF gives, on top of the defaults of the fields the URDF cannot give
/// (BaseParams's traction, drag and wind fields; friction smoothing velocities; gravity 9.81).
/// `file` relative paths are taken relative to `base_dir` (when not empty). Problems are
/// appended to *issues with paths under `pointer` (e.g. "/plant/urdf"); the description is
/// only meaningful when no issue was added.
ModelDescription description_from_urdf(const UrdfSource& source, const std::string& base_dir,
                                       const std::string& pointer, std::vector<ModelIssue>* issues);

/// A plant section with its "urdf" field expanded: the URDF's description in the fields of
/// plant/model_json.hpp, with the section's other fields merged over it (JSON merge patch, so
/// "base": {"traction_coefficient": 0.8} changes that field only). A section without "urdf" is
/// returned as it is. "preset", "fixed_base" and "arm" cannot be given with "urdf" (the URDF
/// gives the robot; named wheel joints make its base mobile). Problems are appended to *issues
/// with paths under `pointer` (e.g. "/plant"); relative URDF paths are taken relative to
/// `base_dir` (the job file's folder; empty: the working directory).
nlohmann::json expand_urdf(const nlohmann::json& plant_section, const std::string& pointer,
                           const std::string& base_dir, std::vector<ModelIssue>* issues);

/// expand_urdf() then description_from_json(): what a job loader calls on its plant section.
/// `job_file` is the job's path (its folder is the base of relative URDF paths; "" for none).
ModelDescription description_from_job_json(const nlohmann::json& plant_section,
                                           const std::string& pointer, const std::string& job_file,
                                           std::vector<ModelIssue>* issues);

}  // namespace plant
