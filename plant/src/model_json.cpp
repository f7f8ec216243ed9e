#include "plant/model_json.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>

#include "common/hash.hpp"

namespace plant {
namespace {

using nlohmann::json;

// At most this many problems are listed (then one more line counts the rest): a description
// with 250,000 broken links is reported in a fraction of a second.
constexpr size_t kMaxIssues = 200;

struct Reader {
  std::vector<ModelIssue>* issues;
  size_t first = issues->size();
  size_t dropped = 0;
  void add(const std::string& p, const std::string& m) {
    if (issues->size() - first < kMaxIssues)
      issues->push_back({p, m});
    else
      ++dropped;
  }

  bool object(const json& j, const std::string& p, std::initializer_list<const char*> allowed) {
    if (!j.is_object()) {
      add(p, std::string("must be an object, got ") + j.type_name());
      return false;
    }
    report_unknown_fields(j, p, allowed,
                          [this](const std::string& q, const std::string& m) { add(q, m); });
    return true;
  }
  void number(const json& j, const char* key, const std::string& p, double* out) {
    if (!j.contains(key)) return;
    const json& v = j.at(key);
    if (!v.is_number()) {
      add(p + "/" + key, std::string("must be a number, got ") + v.type_name());
      return;
    }
    *out = v.get<double>();
  }
  void boolean(const json& j, const char* key, const std::string& p, bool* out) {
    if (!j.contains(key)) return;
    const json& v = j.at(key);
    if (!v.is_boolean()) {
      add(p + "/" + key, std::string("must be true or false, got ") + v.type_name());
      return;
    }
    *out = v.get<bool>();
  }
  void vec3(const json& j, const char* key, const std::string& p, Eigen::Vector3d* out) {
    if (!j.contains(key)) return;
    const json& v = j.at(key);
    if (!v.is_array() || v.size() != 3 ||
        !std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_number(); })) {
      add(p + "/" + key, "must be an array of 3 numbers");
      return;
    }
    for (int i = 0; i < 3; ++i) (*out)(i) = v[static_cast<size_t>(i)].get<double>();
  }
  /// A pose {"position": [m x3], "rpy": [rad x3], "rotation": [[..] x3]} into *T (fields
  /// absent keep *T's). The exact matrix is what a resolved job writes beside the rpy angles,
  /// which do not round-trip to the last bit; the rpy angles, when given too, must agree.
  void pose(const json& j, const char* key, const std::string& parent, Eigen::Isometry3d* T) {
    if (!j.contains(key)) return;
    const std::string mp = parent + "/" + key;
    if (!object(j.at(key), mp, {"position", "rpy", "rotation"})) return;
    const json& pj = j.at(key);
    Eigen::Vector3d pos = T->translation();
    Eigen::Vector3d rpy = T->linear().eulerAngles(2, 1, 0).reverse();
    const bool has_rpy = pj.contains("rpy");
    vec3(pj, "position", mp, &pos);
    vec3(pj, "rpy", mp, &rpy);
    T->translation() = pos;
    const Eigen::Matrix3d from_rpy = rotation_from_rpy(rpy);
    if (has_rpy) T->linear() = from_rpy;
    if (!pj.contains("rotation")) return;
    const json& R = pj.at("rotation");
    Eigen::Matrix3d m;
    bool ok = R.is_array() && R.size() == 3;
    for (size_t i = 0; ok && i < 3; ++i) {
      ok = R[i].is_array() && R[i].size() == 3;
      for (size_t k = 0; ok && k < 3; ++k) {
        ok = R[i][k].is_number() && std::isfinite(R[i][k].get<double>());
        if (ok) m(static_cast<int>(i), static_cast<int>(k)) = R[i][k].get<double>();
      }
    }
    if (!ok) {
      add(mp + "/rotation", "must be 3 rows of 3 finite numbers (a rotation matrix)");
    } else if ((m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
               std::abs(m.determinant() - 1.0) > 1e-9) {
      add(mp + "/rotation", "must be a rotation matrix (orthonormal, determinant 1)");
    } else if (has_rpy && (m - from_rpy).cwiseAbs().maxCoeff() > 1e-9) {
      add(mp + "/rpy", "disagrees with /rotation (give one of them, or both alike)");
    } else {
      T->linear() = m;
    }
  }
  void friction(const json& j, const char* key, const std::string& p, Friction* f) {
    if (!j.contains(key)) return;
    const std::string q = p + "/" + key;
    if (!object(j.at(key), q, {"coulomb", "viscous", "smoothing_velocity"})) return;
    number(j.at(key), "coulomb", q, &f->coulomb);
    number(j.at(key), "viscous", q, &f->viscous);
    number(j.at(key), "smoothing_velocity", q, &f->smoothing_velocity);
  }
};

}  // namespace

void report_unknown_fields(const json& j, const std::string& pointer,
                           std::initializer_list<const char*> allowed,
                           const std::function<void(const std::string&, const std::string&)>& add) {
  const std::set<std::string> ok(allowed.begin(), allowed.end());
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!ok.count(it.key())) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      add(pointer + "/" + it.key(), "unknown field; allowed fields here: " + list);
    }
  }
}

ModelDescription description_from_json(const json& j, const std::string& pointer,
                                       std::vector<ModelIssue>* issues) {
  Reader r{issues};
  const size_t first_issue = r.first;
  ModelDescription d = default_description();
  if (!r.object(j, pointer, {"preset", "fixed_base", "gravity", "base", "arm", "payload"}))
    return d;
  if (j.contains("preset")) {
    const json& p = j.at("preset");
    const std::string name = p.is_string() ? p.get<std::string>() : "";
    if (name == "default")
      d = default_description();
    else if (name == "base_only")
      d = base_only_description();
    else if (name == "fixed_arm")
      d = fixed_arm_description();
    else
      r.add(pointer + "/preset", "must be one of \"default\", \"base_only\", \"fixed_arm\"");
  }
  r.boolean(j, "fixed_base", pointer, &d.fixed_base);
  r.number(j, "gravity", pointer, &d.gravity);
  if (j.contains("base")) {
    const std::string p = pointer + "/base";
    const json& b = j.at("base");
    if (r.object(b, p,
                 {"chassis_mass", "chassis_yaw_inertia", "com_offset", "wheel_radius", "half_track",
                  "wheel_mass", "wheel_spin_inertia", "motor_inertia", "wheel_torque_limit",
                  "wheel_velocity_limit", "traction_coefficient", "drive_load_share",
                  "wheel_friction", "frontal_area", "drag_coefficient", "centre_of_pressure"})) {
      BaseParams& bp = d.base;
      r.number(b, "chassis_mass", p, &bp.chassis_mass);
      r.number(b, "chassis_yaw_inertia", p, &bp.chassis_yaw_inertia);
      r.number(b, "com_offset", p, &bp.com_offset);
      r.number(b, "wheel_radius", p, &bp.wheel_radius);
      r.number(b, "half_track", p, &bp.half_track);
      r.number(b, "wheel_mass", p, &bp.wheel_mass);
      r.number(b, "wheel_spin_inertia", p, &bp.wheel_spin_inertia);
      r.number(b, "motor_inertia", p, &bp.motor_inertia);
      r.number(b, "wheel_torque_limit", p, &bp.wheel_torque_limit);
      r.number(b, "wheel_velocity_limit", p, &bp.wheel_velocity_limit);
      r.number(b, "traction_coefficient", p, &bp.traction_coefficient);
      r.number(b, "drive_load_share", p, &bp.drive_load_share);
      r.friction(b, "wheel_friction", p, &bp.wheel_friction);
      r.number(b, "frontal_area", p, &bp.frontal_area);
      r.number(b, "drag_coefficient", p, &bp.drag_coefficient);
      r.vec3(b, "centre_of_pressure", p, &bp.centre_of_pressure);
    }
  }
  if (j.contains("arm")) {
    const std::string p = pointer + "/arm";
    const json& a = j.at("arm");
    if (r.object(a, p, {"mount", "links"})) {
      r.pose(a, "mount", p, &d.mount);
      if (a.contains("links")) {
        const json& ls = a.at("links");
        if (!ls.is_array()) {
          r.add(p + "/links", std::string("must be an array of links, got ") + ls.type_name());
        } else {
          d.links.clear();
          // Every link is checked, but at most kMaxArmLinks are kept: a description with
          // 250,000 links is refused without holding them all.
          if (ls.size() > static_cast<size_t>(kMaxArmLinks))
            r.add(p + "/links", "at most " + std::to_string(kMaxArmLinks) +
                                    " links are supported, got " + std::to_string(ls.size()));
          auto keep = [&d](const Link& link) {
            if (d.links.size() < static_cast<size_t>(kMaxArmLinks)) d.links.push_back(link);
          };
          for (size_t i = 0; i < ls.size(); ++i) {
            const std::string lp = p + "/links/" + std::to_string(i);
            const json& l = ls[i];
            Link link;
            if (!r.object(l, lp,
                          {"name", "type", "origin", "axis", "a", "alpha", "d", "theta_offset",
                           "after", "mass", "com", "inertia", "armature", "torque_limit",
                           "velocity_limit", "friction"})) {
              keep(link);
              continue;
            }
            // A DH row needs its a; a general joint frame (origin or axis given) does not.
            const bool general = l.contains("origin") || l.contains("axis");
            for (const char* req : {"a", "mass", "inertia"})
              if (!l.contains(req) && !(general && std::string(req) == "a"))
                r.add(lp + "/" + req, "is required for every link");
            if (l.contains("name")) {
              if (l.at("name").is_string())
                link.name = l.at("name").get<std::string>();
              else
                r.add(lp + "/name", "must be a string");
            }
            if (l.contains("type")) {
              const json& t = l.at("type");
              const std::string ts = t.is_string() ? t.get<std::string>() : "";
              if (ts == "revolute")
                link.type = JointType::revolute;
              else if (ts == "prismatic")
                link.type = JointType::prismatic;
              else
                r.add(lp + "/type", "must be \"revolute\" or \"prismatic\"");
            }
            r.pose(l, "origin", lp, &link.origin);
            r.vec3(l, "axis", lp, &link.axis);
            r.pose(l, "after", lp, &link.after);
            r.number(l, "a", lp, &link.a);
            r.number(l, "alpha", lp, &link.alpha);
            r.number(l, "d", lp, &link.d);
            r.number(l, "theta_offset", lp, &link.theta_offset);
            r.number(l, "mass", lp, &link.mass);
            link.com = Eigen::Vector3d(-link.a / 2.0, 0.0, 0.0);  // default: mid-link
            r.vec3(l, "com", lp, &link.com);
            if (l.contains("inertia")) {
              const json& in = l.at("inertia");
              if (in.is_string() && in.get<std::string>() == "slender_rod") {
                link.inertia = slender_rod_inertia(link.mass, std::hypot(link.a, link.d));
              } else if (in.is_array() && in.size() == 3 &&
                         std::all_of(in.begin(), in.end(), [](const json& row) {
                           return row.is_array() && row.size() == 3 &&
                                  std::all_of(row.begin(), row.end(),
                                              [](const json& e) { return e.is_number(); });
                         })) {
                for (int rr = 0; rr < 3; ++rr)
                  for (int c = 0; c < 3; ++c)
                    link.inertia(rr, c) =
                        in[static_cast<size_t>(rr)][static_cast<size_t>(c)].get<double>();
              } else {
                r.add(lp + "/inertia",
                      "must be a 3x3 array of numbers (kg m^2 about the CoM) or \"slender_rod\"");
              }
            }
            r.number(l, "torque_limit", lp, &link.torque_limit);
            r.number(l, "velocity_limit", lp, &link.velocity_limit);
            r.number(l, "armature", lp, &link.armature);
            r.friction(l, "friction", lp, &link.friction);
            keep(link);
          }
        }
      }
    }
  }
  if (j.contains("payload")) {
    const std::string p = pointer + "/payload";
    if (r.object(j.at("payload"), p, {"mass", "offset"})) {
      r.number(j.at("payload"), "mass", p, &d.payload.mass);
      r.vec3(j.at("payload"), "offset", p, &d.payload.offset);
    }
  }
  // Semantic checks too, so that every problem is reported at once; a field that already has
  // a structural problem is not reported twice.
  // (Sets of pointers and of their ancestors: linear in the number of issues.)
  auto ancestors = [](std::string p, const std::function<void(const std::string&)>& f) {
    for (;;) {
      f(p);
      const size_t slash = p.rfind('/');
      if (slash == std::string::npos || p.empty()) break;
      p.erase(slash);
    }
  };
  std::set<std::string> structural, structural_or_above;
  for (auto it = issues->begin() + static_cast<long>(first_issue); it != issues->end(); ++it) {
    structural.insert(it->path);
    ancestors(it->path, [&](const std::string& a) { structural_or_above.insert(a); });
  }
  for (ModelIssue& i : validate(d)) {
    const std::string path = pointer + i.path;
    bool seen = structural_or_above.count(path) > 0;  // a structural issue at or below it
    ancestors(path, [&](const std::string& a) { seen = seen || structural.count(a) > 0; });
    if (!seen) r.add(path, i.message);
  }
  if (r.dropped > 0)
    issues->push_back(
        {pointer, "... and " + std::to_string(r.dropped) + " more problems (fix these first)"});
  return d;
}

json description_to_json(const ModelDescription& d) {
  auto v3 = [](const Eigen::Vector3d& v) { return json::array({v(0), v(1), v(2)}); };
  auto pose = [&v3](const Eigen::Isometry3d& T) {
    const Eigen::Matrix3d R = T.linear();
    return json{{"position", v3(T.translation())},
                {"rpy", v3(R.eulerAngles(2, 1, 0).reverse())},
                {"rotation", {v3(R.row(0)), v3(R.row(1)), v3(R.row(2))}}};
  };
  auto fr = [](const Friction& f) {
    return json{{"coulomb", f.coulomb},
                {"viscous", f.viscous},
                {"smoothing_velocity", f.smoothing_velocity}};
  };
  json links = json::array();
  for (const Link& l : d.links) {
    json in = json::array();
    for (int r = 0; r < 3; ++r)
      in.push_back(json::array({l.inertia(r, 0), l.inertia(r, 1), l.inertia(r, 2)}));
    json link = {
        {"a", l.a},       {"alpha", l.alpha}, {"d", l.d},      {"theta_offset", l.theta_offset},
        {"mass", l.mass}, {"com", v3(l.com)}, {"inertia", in}, {"friction", fr(l.friction)}};
    // The general joint-frame fields only where they differ from a DH row, so that a DH
    // description's JSON (and its hash) is what it is without them.
    if (!l.name.empty()) link["name"] = l.name;
    if (l.type == JointType::prismatic) link["type"] = "prismatic";
    const Eigen::Isometry3d identity = Eigen::Isometry3d::Identity();
    if (l.origin.matrix() != identity.matrix()) link["origin"] = pose(l.origin);
    if (l.axis != Eigen::Vector3d::UnitZ()) link["axis"] = v3(l.axis);
    if (l.after.matrix() != identity.matrix()) link["after"] = pose(l.after);
    if (std::isfinite(l.torque_limit)) link["torque_limit"] = l.torque_limit;  // omitted: no limit
    if (std::isfinite(l.velocity_limit)) link["velocity_limit"] = l.velocity_limit;
    if (l.armature != 0.0) link["armature"] = l.armature;
    links.push_back(link);
  }
  const BaseParams& b = d.base;
  json out{{"fixed_base", d.fixed_base},
           {"gravity", d.gravity},
           {"base",
            {{"chassis_mass", b.chassis_mass},
             {"chassis_yaw_inertia", b.chassis_yaw_inertia},
             {"com_offset", b.com_offset},
             {"wheel_radius", b.wheel_radius},
             {"half_track", b.half_track},
             {"wheel_mass", b.wheel_mass},
             {"wheel_spin_inertia", b.wheel_spin_inertia},
             {"motor_inertia", b.motor_inertia},
             {"wheel_torque_limit", b.wheel_torque_limit},
             {"traction_coefficient", b.traction_coefficient},
             {"drive_load_share", b.drive_load_share},
             {"wheel_friction", fr(b.wheel_friction)},
             {"frontal_area", b.frontal_area},
             {"drag_coefficient", b.drag_coefficient},
             {"centre_of_pressure", v3(b.centre_of_pressure)}}},
           {"arm", {{"mount", pose(d.mount)}, {"links", links}}},
           {"payload", {{"mass", d.payload.mass}, {"offset", v3(d.payload.offset)}}}};
  // Omitted when none is given, like torque_limit, so that such a description's hash stays.
  if (std::isfinite(b.wheel_velocity_limit))
    out["base"]["wheel_velocity_limit"] = b.wheel_velocity_limit;
  return out;
}

std::string description_hash(const ModelDescription& d) {
  return common::fnv1a64_hex(description_to_json(d).dump());
}

}  // namespace plant
