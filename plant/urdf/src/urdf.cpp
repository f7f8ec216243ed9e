#include "plant/urdf.hpp"

#include "common/read_file.hpp"
#include "plant/model_json.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>

namespace plant {
namespace {

constexpr double kGeometryTol = 1e-9;  // m, or relative for inertias: "equal" in a URDF

std::string num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  T.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  return T;
}

// A rigid body lumped at its centre of mass: mass, CoM and inertia about it, in one frame.
struct Lump {
  double m = 0.0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();

  // Adds a body (mass m2, CoM c2, inertia I2 about c2, same frame): the parallel-axis terms of
  // both parts at once, mu d d' with mu = m m2 / (m + m2) and d = c2 - c (exact for one body).
  void add(double m2, const Eigen::Vector3d& c2, const Eigen::Matrix3d& I2) {
    if (!(m2 > 0.0)) return;
    if (m == 0.0) {
      m = m2;
      c = c2;
      I = I2;
      return;
    }
    const double total = m + m2, mu = m * m2 / total;
    const Eigen::Vector3d d = c2 - c;
    I = I + I2 + mu * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    c = (m * c + m2 * c2) / total;
    m = total;
  }
  // Adds a link's <inertial>, the link frame having pose T in this lump's frame.
  void add_link(const urdf::Link& link, const Eigen::Isometry3d& T) {
    if (!link.inertial) return;
    const urdf::Inertial& in = *link.inertial;
    const Eigen::Isometry3d Ti = T * to_isometry(in.origin);
    Eigen::Matrix3d I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    add(in.mass, Ti.translation(), Ti.linear() * I * Ti.linear().transpose());
  }
  // This lump in another frame: F is the pose of this lump's frame in the new one.
  Lump expressed_in(const Eigen::Isometry3d& F) const {
    Lump r;
    r.m = m;
    r.c = F * c;
    r.I = F.linear() * I * F.linear().transpose();
    return r;
  }
};

bool moving(const urdf::Joint& j) {
  return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS ||
         j.type == urdf::Joint::PRISMATIC;
}

std::string joint_kind(const urdf::Joint& j) {
  switch (j.type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

// Every link of the subtree at `link` (pose T in the lump's frame) into `lump`, with every
// joint at its zero position; the subtrees below the joints in `skip` are left out.
void merge_subtree(const urdf::Link& link, const Eigen::Isometry3d& T,
                   const std::function<bool(const urdf::Joint&)>& skip, Lump* lump) {
  lump->add_link(link, T);
  for (size_t k = 0; k < link.child_joints.size(); ++k) {
    const urdf::Joint& j = *link.child_joints[k];
    if (skip(j)) continue;
    merge_subtree(*link.child_links[k], T * to_isometry(j.parent_to_joint_origin_transform), skip,
                  lump);
  }
}

// The pose of `link` in the root link's frame with every joint at zero, and the first joint
// on the way from the root that is not fixed (nullptr when all are).
struct RootPath {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  const urdf::Joint* moving = nullptr;
};
RootPath root_path(const urdf::Link& link) {
  std::vector<const urdf::Joint*> joints;  // root first
  for (const urdf::Link* l = &link; l->parent_joint; l = l->getParent().get())
    joints.insert(joints.begin(), l->parent_joint.get());
  RootPath r;
  for (const urdf::Joint* j : joints) {
    if (!r.moving && j->type != urdf::Joint::FIXED) r.moving = j;
    r.pose = r.pose * to_isometry(j->parent_to_joint_origin_transform);
  }
  return r;
}

double wheel_radius_from_geometry(const urdf::Link& link) {
  auto radius = [](const urdf::GeometrySharedPtr& g) -> double {
    if (!g) return 0.0;
    if (g->type == urdf::Geometry::CYLINDER) return static_cast<const urdf::Cylinder&>(*g).radius;
    if (g->type == urdf::Geometry::SPHERE) return static_cast<const urdf::Sphere&>(*g).radius;
    return 0.0;
  };
  for (const auto& c : link.collision_array)
    if (c && radius(c->geometry) > 0.0) return radius(c->geometry);
  for (const auto& v : link.visual_array)
    if (v && radius(v->geometry) > 0.0) return radius(v->geometry);
  return 0.0;
}

// urdfdom reports what it could not parse through console_bridge's global output handler:
// collected here (one parse at a time) for the issue's message instead of going to stderr.
class CollectingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_WARN) return;
    if (!messages.empty()) messages += "; ";
    messages += text;
  }
  std::string messages;
};

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& text, std::string* messages) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  CollectingHandler handler;
  struct Restore {  // the previous handler comes back however the parse ends
    explicit Restore(console_bridge::OutputHandler* h) { console_bridge::useOutputHandler(h); }
    ~Restore() { console_bridge::restorePreviousOutputHandler(); }
  };
  urdf::ModelInterfaceSharedPtr model;
  {
    const Restore restore(&handler);
    model = urdf::parseURDF(text);
  }
  *messages = handler.messages;
  return model;
}

bool close(double a, double b) {
  return std::abs(a - b) <= kGeometryTol * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}

}  // namespace

ModelDescription description_from_urdf(const UrdfSource& src, const std::string& base_dir,
                                       const std::string& pointer,
                                       std::vector<ModelIssue>* issues) {
  const size_t first = issues->size();
  auto fail = [&](const std::string& field, const std::string& message) {
    issues->push_back({pointer + field, message});
  };
  ModelDescription d;
  d.name = "urdf";
  d.links.clear();
  std::filesystem::path path(src.file);
  if (path.is_relative() && !base_dir.empty()) path = std::filesystem::path(base_dir) / path;
  std::string why;
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) {
    fail("/file",
         "cannot read \"" + path.string() + "\" (" +
             (ec && ec != std::errc::no_such_file_or_directory ? ec.message() : "no such file") +
             ")");
    return d;
  }
  const std::optional<std::string> text = std::filesystem::is_regular_file(status)
                                              ? common::read_bounded_file(path.string(), &why)
                                              : std::optional<std::string>();
  if (!text) {
    fail("/file", "cannot read \"" + path.string() + "\" (" +
                      (why.empty() ? "not a regular file" : why) + ")");
    return d;
  }
  std::string messages;
  const urdf::ModelInterfaceSharedPtr model = parse_urdf(*text, &messages);
  if (!model || !model->getRoot()) {
    fail("/file", "\"" + path.string() + "\" is not a valid URDF (urdfdom: " +
                      (messages.empty() ? "no robot in it" : messages) + ")");
    return d;
  }
  d.name = model->getName();
  const urdf::Link& root = *model->getRoot();

  // --- The arm's chain: tip_link up to base_link. ---
  const std::string base_name = src.base_link.empty() ? root.name : src.base_link;
  const urdf::LinkConstSharedPtr base = model->getLink(base_name);
  const urdf::LinkConstSharedPtr tip =
      src.tip_link.empty() ? nullptr : model->getLink(src.tip_link);
  if (!base) fail("/base_link", "no link \"" + base_name + "\" in the URDF");
  if (src.tip_link.empty()) {
    fail("/tip_link", "is required: the link of the arm's end effector");
  } else if (!tip) {
    fail("/tip_link", "no link \"" + src.tip_link + "\" in the URDF");
  }
  if (issues->size() > first) return d;
  std::vector<const urdf::Joint*> chain;  // base -> tip
  {
    const urdf::Link* l = tip.get();
    while (l != base.get() && l->parent_joint) {
      chain.insert(chain.begin(), l->parent_joint.get());
      l = l->getParent().get();
    }
    if (l != base.get()) {
      fail("/tip_link", "link \"" + tip->name + "\" is not below base_link \"" + base->name + "\"");
      return d;
    }
  }
  const RootPath to_base = root_path(*base);
  if (to_base.moving)
    fail("/base_link",
         "joint \"" + to_base.moving->name + "\" between the root link and base_link is " +
             joint_kind(*to_base.moving) + ": the arm's mount must be fixed to the base");
  int n_moving = 0;
  for (const urdf::Joint* j : chain) {
    if (j->type == urdf::Joint::FLOATING || j->type == urdf::Joint::PLANAR ||
        j->type == urdf::Joint::UNKNOWN)
      fail("/tip_link",
           "joint \"" + j->name + "\" on the arm's chain is " + joint_kind(*j) +
               ": only revolute, continuous, prismatic and fixed joints are supported");
    if (moving(*j)) ++n_moving;
  }
  if (n_moving == 0)
    fail("/tip_link", "no moving joint between \"" + base->name + "\" and \"" + tip->name + "\"");
  if (n_moving > kMaxArmLinks)
    fail("/tip_link", std::to_string(n_moving) + " moving joints between \"" + base->name +
                          "\" and \"" + tip->name + "\"; at most " + std::to_string(kMaxArmLinks) +
                          " are supported");
  if (issues->size() > first) return d;

  // Links: one per moving joint. `pending` is the pose, in the frame of the link being built
  // (or of base_link before the first moving joint), of the chain link reached so far.
  const urdf::Joint* first_moving = nullptr;
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();
  std::vector<Lump> lumps;
  auto on_chain = [&](const urdf::Joint& j) {
    for (const urdf::Joint* c : chain)
      if (c == &j) return true;
    return false;
  };
  for (const urdf::Joint* j : chain) {
    const Eigen::Isometry3d origin = to_isometry(j->parent_to_joint_origin_transform);
    const urdf::Link& child = *model->getLink(j->child_link_name);
    if (!moving(*j)) {
      pending = pending * origin;
    } else {
      if (!first_moving) first_moving = j;
      Link l;
      l.name = j->name;
      l.type = j->type == urdf::Joint::PRISMATIC ? JointType::prismatic : JointType::revolute;
      l.origin = pending * origin;
      const Eigen::Vector3d axis(j->axis.x, j->axis.y, j->axis.z);
      if (!(axis.norm() > 0.0)) {
        fail("/tip_link", "joint \"" + j->name + "\" has a zero axis");
        return d;
      }
      l.axis = axis.normalized();
      if (j->limits && j->limits->effort > 0.0) l.torque_limit = j->limits->effort;
      if (j->limits && j->limits->velocity > 0.0) l.velocity_limit = j->limits->velocity;
      if (j->dynamics) {
        l.friction.viscous = j->dynamics->damping;
        l.friction.coulomb = j->dynamics->friction;
      }
      d.links.push_back(l);
      lumps.emplace_back();
      pending = Eigen::Isometry3d::Identity();
    }
    if (!lumps.empty())  // the child and what hangs off it, except the chain's next joint
      merge_subtree(child, pending, on_chain, &lumps.back());
  }
  for (const auto& [joint, value] : src.armature) {
    bool found = false;
    for (Link& l : d.links) {
      if (l.name != joint) continue;
      l.armature = value;
      found = true;
    }
    if (!found) fail("/armature/" + joint, "no moving joint \"" + joint + "\" on the arm's chain");
  }
  // The last link's frame is the tip link's: the fixed joints after the last moving joint are
  // its tail, and its inertial data are expressed in the tip frame.
  d.links.back().after = pending;
  lumps.back() = lumps.back().expressed_in(pending.inverse());
  for (size_t i = 0; i < d.links.size(); ++i) {
    const Lump& b = lumps[i];
    if (!(b.m > 0.0)) {
      fail("/tip_link", "the link moved by joint \"" + d.links[i].name +
                            "\" has no mass: give it an <inertial> with a mass > 0");
    }
    d.links[i].mass = b.m;
    d.links[i].com = b.c;
    d.links[i].inertia = 0.5 * (b.I + b.I.transpose());
  }

  // Frame {0} is the first joint's frame: its origin, taken from base_link's pose in the
  // frame of the mount's parent (B, or the world), becomes the mount.
  auto set_mount = [&d, &to_base](const Eigen::Isometry3d& parent_T_root) {
    d.mount = parent_T_root * to_base.pose * d.links.front().origin;
    d.links.front().origin = Eigen::Isometry3d::Identity();
  };

  // --- The base. ---
  const bool mobile = !src.right_wheel_joint.empty() || !src.left_wheel_joint.empty();
  d.fixed_base = !mobile;
  if (!mobile) {
    set_mount(Eigen::Isometry3d::Identity());
    return d;
  }
  struct Wheel {
    const urdf::Joint* joint = nullptr;
    Eigen::Vector3d centre;
    Lump lump;
    double radius = 0.0;
  };
  Wheel wheels[2];
  const std::string* names[2] = {&src.right_wheel_joint, &src.left_wheel_joint};
  const char* fields[2] = {"/wheels/right", "/wheels/left"};
  for (int k = 0; k < 2; ++k) {
    if (names[k]->empty()) {
      fail(fields[k], "is required when the other wheel joint is given");
      continue;
    }
    const urdf::JointConstSharedPtr j = model->getJoint(*names[k]);
    if (!j) {
      fail(fields[k], "no joint \"" + *names[k] + "\" in the URDF");
      continue;
    }
    if (j->type != urdf::Joint::REVOLUTE && j->type != urdf::Joint::CONTINUOUS) {
      fail(fields[k], "joint \"" + j->name + "\" is " + joint_kind(*j) +
                          ": a drive wheel turns on a revolute or continuous joint");
      continue;
    }
    if (on_chain(*j)) {
      fail(fields[k], "joint \"" + j->name + "\" is on the arm's chain");
      continue;
    }
    const RootPath to_parent = root_path(*model->getLink(j->parent_link_name));
    if (to_parent.moving) {
      fail(fields[k], "joint \"" + j->name + "\" hangs below a moving joint: a drive wheel's " +
                          "axle must be fixed to the root link");
      continue;
    }
    const Eigen::Isometry3d T = to_parent.pose * to_isometry(j->parent_to_joint_origin_transform);
    const Eigen::Vector3d axis =
        T.linear() * Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z).normalized();
    if (axis.cross(Eigen::Vector3d::UnitY()).norm() > kGeometryTol) {
      fail(fields[k], "joint \"" + j->name + "\" turns about (" + num(axis.x()) + ", " +
                          num(axis.y()) + ", " + num(axis.z()) +
                          ") in the root link's frame: a drive wheel's axis must be its y axis");
      continue;
    }
    Wheel& w = wheels[k];
    w.joint = j.get();
    w.centre = T.translation();
    const urdf::Link& wl = *model->getLink(j->child_link_name);
    merge_subtree(
        wl, T, [](const urdf::Joint&) { return false; }, &w.lump);
    w.radius = src.wheel_radius ? *src.wheel_radius : wheel_radius_from_geometry(wl);
    if (!(w.radius > 0.0))
      fail(fields[k], "link \"" + wl.name + "\" has no cylinder or sphere geometry to take the " +
                          "wheel radius from: give /wheels/radius");
    if (!(w.lump.m > 0.0)) {
      fail(fields[k], "link \"" + wl.name + "\" has no mass: give it an <inertial>");
      continue;
    }
    if ((w.lump.c - w.centre).norm() > kGeometryTol)
      fail(fields[k], "the centre of mass of \"" + wl.name + "\" is " +
                          num((w.lump.c - w.centre).norm()) +
                          " m off its axle: the plant's wheels are balanced");
    const Eigen::Matrix3d& I = w.lump.I;
    const double scale = std::max(1e-12, I.cwiseAbs().maxCoeff());
    if (std::abs(I(0, 0) - I(2, 2)) > kGeometryTol * scale ||
        std::abs(I(0, 1)) + std::abs(I(0, 2)) + std::abs(I(1, 2)) > kGeometryTol * scale)
      fail(fields[k], "the inertia of \"" + wl.name + "\" is not symmetric about its axle " +
                          "(Ixx = Izz and no products of inertia in the root link's axes)");
  }
  if (issues->size() > first) return d;
  const Wheel &right = wheels[0], &left = wheels[1];
  if (!close(right.centre.x(), left.centre.x()) || !close(right.centre.z(), left.centre.z()))
    fail("/wheels", "the wheel centres must share x and z in the root link's frame (right at (" +
                        num(right.centre.x()) + ", " + num(right.centre.z()) + "), left at (" +
                        num(left.centre.x()) + ", " + num(left.centre.z()) + "))");
  if (!(right.centre.y() < left.centre.y()))
    fail("/wheels/right", "the right wheel must be at a smaller y than the left one");
  if (!close(right.lump.m, left.lump.m) || !close(right.lump.I(1, 1), left.lump.I(1, 1)) ||
      !close(right.lump.I(0, 0), left.lump.I(0, 0)) || !close(right.radius, left.radius))
    fail("/wheels", "the two wheels must have the same mass, inertia and radius");
  if (issues->size() > first) return d;

  BaseParams& b = d.base;
  const Eigen::Vector3d mid = 0.5 * (right.centre + left.centre);
  Eigen::Isometry3d root_T_B = Eigen::Isometry3d::Identity();
  root_T_B.translation() = mid;
  b.wheel_radius = right.radius;
  b.half_track = src.half_track ? *src.half_track : 0.5 * (left.centre.y() - right.centre.y());
  b.wheel_mass = right.lump.m;
  b.wheel_spin_inertia = right.lump.I(1, 1);
  b.motor_inertia = right.lump.I(0, 0);
  const urdf::Joint& rj = *right.joint;
  if (rj.limits && rj.limits->effort > 0.0) b.wheel_torque_limit = rj.limits->effort;
  if (rj.limits && rj.limits->velocity > 0.0) b.wheel_velocity_limit = rj.limits->velocity;
  b.wheel_friction = Friction{};
  if (rj.dynamics) {
    b.wheel_friction.viscous = rj.dynamics->damping;
    b.wheel_friction.coulomb = rj.dynamics->friction;
  }
  // The chassis: every link but the arm's moving part and the wheels, in B.
  Lump chassis;
  merge_subtree(
      root, root_T_B.inverse(),
      [&](const urdf::Joint& j) {
        return &j == first_moving || &j == right.joint || &j == left.joint;
      },
      &chassis);
  if (!(chassis.m > 0.0)) {
    fail("", "the chassis (the links that are neither arm nor wheels) has no mass");
    return d;
  }
  if (std::abs(chassis.c.y()) > kGeometryTol)
    fail("", "the chassis centre of mass is " + num(chassis.c.y()) +
                 " m to the side of the base's x axis: the plant's chassis has it on x_B");
  b.chassis_mass = chassis.m;
  b.com_offset = chassis.c.x();
  b.chassis_yaw_inertia = chassis.I(2, 2);
  set_mount(root_T_B.inverse());
  return d;
}

nlohmann::json expand_urdf(const nlohmann::json& j, const std::string& pointer,
                           const std::string& base_dir, std::vector<ModelIssue>* issues) {
  using nlohmann::json;
  if (!j.is_object() || !j.contains("urdf")) return j;
  const size_t first = issues->size();
  const std::string up = pointer + "/urdf";
  const json& u = j.at("urdf");
  auto add = [&](const std::string& p, const std::string& m) { issues->push_back({p, m}); };
  if (!u.is_object()) {
    add(up, std::string("must be an object, got ") + u.type_name());
    return j;
  }
  UrdfSource src;
  auto text = [&](const json& obj, const char* key, const std::string& p, std::string* out) {
    if (!obj.contains(key)) return;
    if (obj.at(key).is_string() && !obj.at(key).get<std::string>().empty())
      *out = obj.at(key).get<std::string>();
    else
      add(p + "/" + key, "must be a non-empty string");
  };
  auto length = [&](const json& obj, const char* key, const std::string& p,
                    std::optional<double>* out) {
    if (!obj.contains(key)) return;
    const json& v = obj.at(key);
    if (v.is_number() && v.get<double>() > 0.0 && std::isfinite(v.get<double>()))
      *out = v.get<double>();
    else
      add(p + "/" + key, "must be a number > 0 (m)");
  };
  report_unknown_fields(u, up, {"file", "base_link", "tip_link", "wheels", "armature"}, add);
  if (u.contains("armature")) {
    const json& a = u.at("armature");
    if (!a.is_object()) {
      add(up + "/armature", "must be an object of joint name: kg m^2");
    } else {
      for (auto it = a.begin(); it != a.end(); ++it) {
        if (it->is_number() && it->get<double>() >= 0.0 && std::isfinite(it->get<double>()))
          src.armature[it.key()] = it->get<double>();
        else
          add(up + "/armature/" + it.key(),
              "must be a number >= 0 (kg m^2; kg for a prismatic joint)");
      }
    }
  }
  if (!u.contains("file")) add(up + "/file", "is required: the path of the URDF file");
  text(u, "file", up, &src.file);
  text(u, "base_link", up, &src.base_link);
  text(u, "tip_link", up, &src.tip_link);
  if (u.contains("wheels")) {
    const std::string wp = up + "/wheels";
    const json& w = u.at("wheels");
    if (!w.is_object()) {
      add(wp, std::string("must be an object, got ") + w.type_name());
    } else {
      report_unknown_fields(w, wp, {"right", "left", "radius", "half_track"}, add);
      text(w, "right", wp, &src.right_wheel_joint);
      text(w, "left", wp, &src.left_wheel_joint);
      length(w, "radius", wp, &src.wheel_radius);
      length(w, "half_track", wp, &src.half_track);
    }
  }
  for (const char* key : {"preset", "fixed_base", "arm"})
    if (j.contains(key))
      add(pointer + "/" + key,
          std::string("cannot be given with urdf (the URDF gives the robot") +
              (std::string(key) == "fixed_base" ? "; named wheel joints make its base mobile)"
                                                : ")"));
  if (issues->size() > first) return j;
  const ModelDescription d = description_from_urdf(src, base_dir, up, issues);
  if (issues->size() > first) return j;
  json out = description_to_json(d);
  json rest = j;
  rest.erase("urdf");
  out.merge_patch(rest);
  return out;
}

ModelDescription description_from_job_json(const nlohmann::json& plant_section,
                                           const std::string& pointer, const std::string& job_file,
                                           std::vector<ModelIssue>* issues) {
  const size_t first = issues->size();
  const std::string base_dir =
      job_file.empty() ? "" : std::filesystem::path(job_file).parent_path().string();
  const nlohmann::json expanded = expand_urdf(plant_section, pointer, base_dir, issues);
  if (issues->size() > first) return default_description();
  return description_from_json(expanded, pointer, issues);
}

}  // namespace plant
