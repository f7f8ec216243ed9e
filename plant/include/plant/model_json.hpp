// Reading a plant description from the `plant` section of a job (JSON). Every field is
// documented with its unit in docs/plant.md. Unknown fields and wrong types are reported with
// their JSON pointer; nothing is built from a description with problems.
//
// Layout (all fields optional; a preset supplies the defaults, fields present override it):
//   { "preset": "default" | "base_only" | "fixed_arm",
//     "fixed_base": bool, "gravity": m/s^2,
//     "base": { "chassis_mass": kg, "chassis_yaw_inertia": kg m^2, "com_offset": m,
//               "wheel_radius": m, "half_track": m, "wheel_mass": kg,
//               "wheel_spin_inertia": kg m^2, "motor_inertia": kg m^2,
//               "wheel_torque_limit": N m, "wheel_friction": FRICTION,
//               "frontal_area": m^2, "drag_coefficient": -, "centre_of_pressure": [m, m, m] },
//     "arm": { "mount": { "position": [m, m, m], "rpy": [rad, rad, rad] },
//              "links": [ { "name": s, "type": "revolute" | "prismatic",
//                           "origin": POSE, "axis": [-, -, -], "after": POSE,
//                           "a": m, "alpha": rad, "d": m, "theta_offset": rad, "mass": kg,
//                           "com": [m, m, m], "inertia": [[kg m^2 x3] x3] | "slender_rod",
//                           "torque_limit": N m, "friction": FRICTION } ] },
//     "payload": { "mass": kg, "offset": [m, m, m] } }
//   FRICTION = { "coulomb": N m, "viscous": N m s/rad, "smoothing_velocity": rad/s }
//   POSE = { "position": [m, m, m], "rpy": [rad, rad, rad], "rotation": [[-, -, -] x3] }
// A job's plant section may also name a URDF file ("urdf"): the job loader expands it into
// these fields first (plant/urdf.hpp, expand_urdf()).
// When "links" is given it replaces the preset's links entirely.
#pragma once

#include <functional>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plant/model.hpp"

namespace plant {

/// Parses `j` (the plant section) into a description. Problems are appended to *issues with
/// pointers prefixed by `pointer` (e.g. "/plant"); the returned description is only
/// meaningful when no issue was added. Includes the semantic checks of plant::validate().
ModelDescription description_from_json(const nlohmann::json& j, const std::string& pointer,
                                       std::vector<ModelIssue>* issues);

/// Reports, through add(pointer, message), each field of the object `j` that is not in
/// `allowed` ("unknown field; allowed fields here: ..."): the check of every object of a plant
/// section, the URDF import's included.
void report_unknown_fields(const nlohmann::json& j, const std::string& pointer,
                           std::initializer_list<const char*> allowed,
                           const std::function<void(const std::string&, const std::string&)>& add);

/// The description as JSON (every field explicit): what a job "as resolved" shows.
nlohmann::json description_to_json(const ModelDescription& d);

/// Identity of a plant: common::fnv1a64_hex of description_to_json(d).dump() (16 hex digits).
/// Two descriptions hash alike when every field of their JSON form is equal (the name is not
/// part of it); a change of any mass, length, limit or friction coefficient changes the hash.
std::string description_hash(const ModelDescription& d);

}  // namespace plant
