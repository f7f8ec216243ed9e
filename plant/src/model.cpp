#include "plant/model.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <sstream>

namespace plant {
namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void check_positive(std::vector<ModelIssue>& out, const std::string& path, double v) {
  if (!std::isfinite(v) || !(v > 0.0))
    out.push_back({path, "must be a finite number > 0, got " + fmt(v)});
}
void check_nonnegative(std::vector<ModelIssue>& out, const std::string& path, double v) {
  if (!std::isfinite(v) || v < 0.0)
    out.push_back({path, "must be a finite number >= 0, got " + fmt(v)});
}
void check_finite(std::vector<ModelIssue>& out, const std::string& path, double v) {
  if (!std::isfinite(v)) out.push_back({path, "must be finite, got " + fmt(v)});
}

void check_pose(std::vector<ModelIssue>& out, const std::string& path, const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  if (!T.matrix().allFinite()) {
    out.push_back({path, "must contain finite numbers"});
  } else if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
             std::abs(R.determinant() - 1.0) > 1e-9) {
    out.push_back({path, "its rotation must be a rotation matrix (orthonormal, determinant 1)"});
  }
}

void check_friction(std::vector<ModelIssue>& out, const std::string& path, const Friction& f) {
  check_nonnegative(out, path + "/coulomb", f.coulomb);
  check_nonnegative(out, path + "/viscous", f.viscous);
  check_positive(out, path + "/smoothing_velocity", f.smoothing_velocity);
}

// A physical inertia tensor about the CoM: symmetric, positive semi-definite, and its
// principal moments satisfy the triangle inequality (a slender rod's zero axial moment is
// allowed: it is the limit of a thin body).
void check_inertia(std::vector<ModelIssue>& out, const std::string& path,
                   const Eigen::Matrix3d& I) {
  if (!I.allFinite()) {
    out.push_back({path, "must contain finite numbers"});
    return;
  }
  const double scale = std::max(1e-12, I.cwiseAbs().maxCoeff());
  if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) {
    out.push_back({path, "must be symmetric"});
    return;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  const Eigen::Vector3d l = es.eigenvalues();
  const double tol = 1e-12 * scale;
  if (l.minCoeff() < -tol) {
    out.push_back({path, "must be positive semi-definite (principal moments " + fmt(l(0)) + ", " +
                             fmt(l(1)) + ", " + fmt(l(2)) + ")"});
    return;
  }
  if (l(0) + l(1) < l(2) - tol) {
    out.push_back({path, "principal moments must satisfy the triangle inequality I1 + I2 >= I3"});
  }
}

}  // namespace

ModelError::ModelError(std::vector<ModelIssue> issues)
    : std::invalid_argument([&] {
        std::string s = "invalid plant description:";
        for (const auto& i : issues) s += "\n  " + i.path + ": " + i.message;
        return s;
      }()),
      issues_(std::move(issues)) {}

std::vector<ModelIssue> validate(const ModelDescription& d) {
  std::vector<ModelIssue> out;
  check_positive(out, "/gravity", d.gravity);
  if (!d.fixed_base) {
    const BaseParams& b = d.base;
    check_positive(out, "/base/chassis_mass", b.chassis_mass);
    check_nonnegative(out, "/base/chassis_yaw_inertia", b.chassis_yaw_inertia);
    check_finite(out, "/base/com_offset", b.com_offset);
    check_positive(out, "/base/wheel_radius", b.wheel_radius);
    check_positive(out, "/base/half_track", b.half_track);
    check_positive(out, "/base/wheel_mass", b.wheel_mass);
    check_positive(out, "/base/wheel_spin_inertia", b.wheel_spin_inertia);
    check_nonnegative(out, "/base/motor_inertia", b.motor_inertia);
    check_positive(out, "/base/wheel_torque_limit", b.wheel_torque_limit);
    if (!(b.wheel_velocity_limit > 0.0))
      out.push_back({"/base/wheel_velocity_limit",
                     "must be > 0 (or omitted for none), got " + fmt(b.wheel_velocity_limit)});
    check_positive(out, "/base/traction_coefficient", b.traction_coefficient);
    if (!(b.drive_load_share > 0.0 && b.drive_load_share <= 1.0))
      out.push_back(
          {"/base/drive_load_share", "must be in (0, 1], got " + fmt(b.drive_load_share)});
    check_friction(out, "/base/wheel_friction", b.wheel_friction);
    check_nonnegative(out, "/base/frontal_area", b.frontal_area);
    check_nonnegative(out, "/base/drag_coefficient", b.drag_coefficient);
    if (!b.centre_of_pressure.allFinite())
      out.push_back({"/base/centre_of_pressure", "must contain finite numbers"});
  }
  if (d.fixed_base && d.links.empty())
    out.push_back({"/arm/links", "a fixed-base model needs at least one link"});
  if (static_cast<int>(d.links.size()) > kMaxArmLinks)
    out.push_back({"/arm/links", "at most " + std::to_string(kMaxArmLinks) +
                                     " links are supported, got " +
                                     std::to_string(d.links.size())});
  check_pose(out, "/arm/mount", d.mount);
  for (size_t i = 0; i < d.links.size(); ++i) {
    const Link& l = d.links[i];
    const std::string p = "/arm/links/" + std::to_string(i);
    check_finite(out, p + "/a", l.a);
    check_finite(out, p + "/alpha", l.alpha);
    check_finite(out, p + "/d", l.d);
    check_finite(out, p + "/theta_offset", l.theta_offset);
    check_pose(out, p + "/origin", l.origin);
    check_pose(out, p + "/after", l.after);
    if (!l.axis.allFinite() || std::abs(l.axis.norm() - 1.0) > 1e-12)
      out.push_back({p + "/axis", "must be a unit vector, got norm " + fmt(l.axis.norm())});
    check_positive(out, p + "/mass", l.mass);
    if (!l.com.allFinite()) out.push_back({p + "/com", "must contain finite numbers"});
    check_inertia(out, p + "/inertia", l.inertia);
    if (!(l.torque_limit > 0.0))  // +inf allowed: no saturation
      out.push_back({p + "/torque_limit",
                     "must be > 0 (or omitted for no limit), got " + fmt(l.torque_limit)});
    check_nonnegative(out, p + "/armature", l.armature);
    if (!(l.velocity_limit > 0.0))
      out.push_back({p + "/velocity_limit",
                     "must be > 0 (or omitted for none), got " + fmt(l.velocity_limit)});
    check_friction(out, p + "/friction", l.friction);
  }
  // Coordinate names (a joint's name, or q<i+1>) must be unique and, on a mobile base, differ
  // from the base's; so must the effort names (tau_<name> or tau_<i+1>: a joint called R would
  // give the right wheel's tau_R, a joint called 2 an unnamed second joint's tau_2).
  auto coordinate = [&d](size_t k) {
    return d.links[k].name.empty() ? "q" + std::to_string(k + 1) : d.links[k].name;
  };
  auto effort = [&d](size_t k) {
    return d.links[k].name.empty() ? std::to_string(k + 1) : d.links[k].name;
  };
  for (size_t i = 0; i < d.links.size(); ++i) {
    const std::string& name = d.links[i].name;
    if (name.empty()) continue;
    const bool reserved =
        !d.fixed_base && (name == "x" || name == "y" || name == "phi" || name == "theta_R" ||
                          name == "theta_L" || name == "R" || name == "L");
    bool repeated = false;
    for (size_t k = 0; k < d.links.size(); ++k)
      repeated = repeated || (k != i && (coordinate(k) == name || effort(k) == name));
    if (reserved || repeated || name.find_first_of(" ,\"\n\t") != std::string::npos)
      out.push_back({"/arm/links/" + std::to_string(i) + "/name",
                     "must be unique, not a base coordinate name and free of spaces, commas "
                     "and quotes, got \"" +
                         name + "\""});
  }
  check_nonnegative(out, "/payload/mass", d.payload.mass);
  if (!d.payload.offset.allFinite())
    out.push_back({"/payload/offset", "must contain finite numbers"});
  if (d.payload.mass > 0.0 && d.links.empty())
    out.push_back({"/payload/mass", "a payload needs an arm to carry it (no links given)"});
  return out;
}

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy(2), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy(1), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy(0), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

bool Link::standard_dh() const {
  return type == JointType::revolute && origin.matrix() == Eigen::Matrix4d::Identity() &&
         axis == Eigen::Vector3d::UnitZ();
}

Eigen::Matrix3d slender_rod_inertia(double mass, double length) {
  const double i = mass * length * length / 12.0;
  return Eigen::Vector3d(0.0, i, i).asDiagonal();
}

namespace {
std::vector<Link> seed_planar_arm() {
  const double len[3] = {0.30, 0.25, 0.15};
  const double mass[3] = {2.0, 1.5, 0.5};
  const double limit[3] = {20.0, 10.0, 5.0};
  std::vector<Link> links;
  for (int i = 0; i < 3; ++i) {
    Link l;
    l.a = len[i];
    l.mass = mass[i];
    l.com = Eigen::Vector3d(-len[i] / 2.0, 0.0, 0.0);  // frame {i} sits at the link's far end
    l.inertia = slender_rod_inertia(mass[i], len[i]);
    l.torque_limit = limit[i];
    l.friction = Friction{0.05, 0.02, 0.01};
    links.push_back(l);
  }
  return links;
}
}  // namespace

ModelDescription default_description() {
  ModelDescription d;
  d.name = "default";
  d.base.wheel_friction = Friction{0.05, 0.01, 0.01};
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.translation() = Eigen::Vector3d(0.10, 0.0, 0.25);
  mount.linear() = Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  d.mount = mount;
  d.links = seed_planar_arm();
  return d;
}

ModelDescription base_only_description() {
  ModelDescription d = default_description();
  d.name = "base_only";
  d.links.clear();
  return d;
}

ModelDescription fixed_arm_description() {
  ModelDescription d = default_description();
  d.name = "fixed_arm";
  d.fixed_base = true;
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.linear() = Eigen::AngleAxisd(M_PI / 2.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  d.mount = mount;
  return d;
}

Model::Model(ModelDescription description) : d_(std::move(description)) {
  auto issues = validate(d_);
  if (!issues.empty()) throw ModelError(std::move(issues));
  links_ = d_.links;
  n_ = static_cast<int>(links_.size());
  // Merge the payload into the last link (parallel-axis theorem); exact for a point mass.
  if (d_.payload.mass > 0.0) {
    Link& last = links_.back();
    const double m1 = last.mass, m2 = d_.payload.mass, m = m1 + m2;
    const Eigen::Vector3d c = (m1 * last.com + m2 * d_.payload.offset) / m;
    auto shift = [](double mass, const Eigen::Vector3d& r) {
      return mass * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
    };
    last.inertia = last.inertia + shift(m1, last.com - c) + shift(m2, d_.payload.offset - c);
    last.com = c;
    last.mass = m;
  }
  nq_ = (d_.fixed_base ? 0 : 5) + n_;
  nv_ = (d_.fixed_base ? 0 : 2) + n_;
  torque_limits_.resize(nv_);
  velocity_limits_.resize(nv_);
  friction_.clear();
  total_mass_ = 0.0;
  if (!d_.fixed_base) {
    torque_limits_(0) = torque_limits_(1) = d_.base.wheel_torque_limit;
    velocity_limits_(0) = velocity_limits_(1) = d_.base.wheel_velocity_limit;
    friction_.push_back(d_.base.wheel_friction);
    friction_.push_back(d_.base.wheel_friction);
    total_mass_ += d_.base.chassis_mass + 2.0 * d_.base.wheel_mass;
    q_names_ = {"x", "y", "phi", "theta_R", "theta_L"};
    v_names_ = {"theta_R_dot", "theta_L_dot"};
    tau_names_ = {"tau_R", "tau_L"};
  }
  for (int i = 0; i < n_; ++i) {
    torque_limits_(arm_v_offset() + i) = links_[static_cast<size_t>(i)].torque_limit;
    velocity_limits_(arm_v_offset() + i) = links_[static_cast<size_t>(i)].velocity_limit;
    friction_.push_back(links_[static_cast<size_t>(i)].friction);
    total_mass_ += links_[static_cast<size_t>(i)].mass;
    const Link& l = links_[static_cast<size_t>(i)];
    standard_dh_[static_cast<size_t>(i)] = l.standard_dh();
    has_after_[static_cast<size_t>(i)] = l.after.matrix() != Eigen::Matrix4d::Identity();
    if (l.type != JointType::revolute) all_revolute_ = false;
    const std::string q = l.name.empty() ? "q" + std::to_string(i + 1) : l.name;
    q_names_.push_back(q);
    v_names_.push_back(q + "_dot");
    tau_names_.push_back(l.name.empty() ? "tau_" + std::to_string(i + 1) : "tau_" + l.name);
  }
}

Model Model::with_payload(const Payload& payload) const {
  ModelDescription d = d_;
  d.payload = payload;
  return Model(std::move(d));
}

}  // namespace plant
