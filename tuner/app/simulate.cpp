// `tuner simulate JOB.json [--trace out.csv] [--json]`: one open-loop rollout of the plant
// section of a job. The closed-loop form (a controller and its gains) arrives with the
// controllers layer.
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "plant/disturbance.hpp"
#include "plant/dynamics.hpp"
#include "plant/integrator.hpp"
#include "plant/kinematics.hpp"
#include "plant/model_json.hpp"
#include "plant/urdf.hpp"

namespace tuner_cli {
namespace {

using nlohmann::json;

struct OpenLoopJob {
  plant::ModelDescription plant;
  double dt = 1e-3, duration = 2.0;
  plant::Integrator integrator = plant::Integrator::kRk4;
  std::vector<double> q0, eta0;
  std::string controller = "none";
  std::vector<double> torque;
};

void read_vector(const json& j, const std::string& key, const std::string& ptr,
                 std::vector<double>* out, std::vector<InputIssue>* issues) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if (!v.is_array()) {
    issues->push_back({ptr + "/" + key, "must be an array of numbers"});
    return;
  }
  out->clear();
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number()) {
      issues->push_back({ptr + "/" + key + "/" + std::to_string(i), "must be a number"});
      continue;
    }
    out->push_back(v[i].get<double>());
  }
}

OpenLoopJob parse_job(const std::string& file, const json& j) {
  std::vector<InputIssue> issues;
  OpenLoopJob job;
  if (!j.is_object()) throw InputError(file, {{"", "a job must be a JSON object"}});
  std::vector<plant::ModelIssue> mi;
  job.plant =
      plant::description_from_job_json(j.value("plant", json::object()), "/plant", file, &mi);
  for (auto& i : mi) issues.push_back({i.path, i.message});
  if (j.contains("simulation")) {
    const json& s = j.at("simulation");
    auto num = [&](const char* k, double* out) {
      if (!s.contains(k)) return;
      if (!s.at(k).is_number()) {
        issues.push_back({std::string("/simulation/") + k, "must be a number"});
        return;
      }
      *out = s.at(k).get<double>();
    };
    num("dt", &job.dt);
    num("duration", &job.duration);
    if (!(job.dt > 0 && job.dt <= 0.1))
      issues.push_back({"/simulation/dt", "must be in (0, 0.1] s"});
    if (!(job.duration > 0 && job.duration <= 3600))
      issues.push_back({"/simulation/duration", "must be in (0, 3600] s"});
    if (s.contains("integrator")) {
      try {
        job.integrator = plant::integrator_from_string(s.at("integrator").get<std::string>());
      } catch (const std::exception& e) {
        issues.push_back(
            {"/simulation/integrator", "allowed values are \"rk4\", \"semi_implicit_euler\""});
      }
    }
    if (s.contains("initial_state")) {
      read_vector(s.at("initial_state"), "q", "/simulation/initial_state", &job.q0, &issues);
      read_vector(s.at("initial_state"), "eta", "/simulation/initial_state", &job.eta0, &issues);
    }
  }
  if (j.contains("controller")) {
    const json& c = j.at("controller");
    job.controller = c.value("type", std::string("none"));
    if (job.controller != "none" && job.controller != "constant")
      issues.push_back(
          {"/controller/type", "open-loop simulation supports \"none\" and \"constant\""});
    read_vector(c, "torque", "/controller", &job.torque, &issues);
  }
  if (!issues.empty()) throw InputError(file, issues);
  const plant::Model m(job.plant);
  if (!job.q0.empty() && static_cast<int>(job.q0.size()) != m.nq())
    issues.push_back(
        {"/simulation/initial_state/q",
         "expected " + std::to_string(m.nq()) + " values, got " + std::to_string(job.q0.size())});
  if (!job.eta0.empty() && static_cast<int>(job.eta0.size()) != m.nv())
    issues.push_back(
        {"/simulation/initial_state/eta",
         "expected " + std::to_string(m.nv()) + " values, got " + std::to_string(job.eta0.size())});
  if (job.controller == "constant" && static_cast<int>(job.torque.size()) != m.nv())
    issues.push_back({"/controller/torque", "expected " + std::to_string(m.nv()) +
                                                " values (one per input), got " +
                                                std::to_string(job.torque.size())});
  if (!issues.empty()) throw InputError(file, issues);
  return job;
}

}  // namespace

namespace {
bool is_open_loop(const json& j) {
  if (!j.is_object()) return true;
  const std::string type = j.contains("controller") && j["controller"].is_object()
                               ? j["controller"].value("type", std::string("fosmc"))
                               : std::string("fosmc");
  return type == "none" || type == "constant";
}
}  // namespace

int run_simulate_open_loop(const std::string& job_path, const std::string& trace_path,
                           bool json_output);

int run_simulate(const SimulateOptions& o) {
  const json given = read_json_file(o.job_path);
  if (is_open_loop(given)) {
    if (!o.gains_path.empty() || !o.scenario.empty() || o.seed)
      throw InputError(
          o.job_path,
          {{"/controller/type", "--gains, --scenario and --seed need a closed-loop controller"}});
    return run_simulate_open_loop(o.job_path, o.trace_path, o.json_output);
  }
  return run_simulate_closed_loop(o, given);
}

int run_simulate_open_loop(const std::string& job_path, const std::string& trace_path,
                           bool json_output) {
  const OpenLoopJob job = parse_job(job_path, read_json_file(job_path));
  const plant::Model model(job.plant);
  plant::Data data(model);
  plant::State s = plant::zero_state(model);
  for (size_t i = 0; i < job.q0.size(); ++i) s.q(static_cast<int>(i)) = job.q0[i];
  for (size_t i = 0; i < job.eta0.size(); ++i) s.eta(static_cast<int>(i)) = job.eta0[i];
  plant::VecV tau = plant::VecV::Zero(model.nv());
  for (size_t i = 0; i < job.torque.size(); ++i) tau(static_cast<int>(i)) = job.torque[i];

  std::ostringstream csv;
  csv << std::setprecision(17);
  const bool trace = !trace_path.empty();
  if (trace) {
    csv << "time_s";
    for (const auto& n : q_columns(model)) csv << ',' << n;
    for (const auto& n : v_columns(model)) csv << ',' << n;
    for (const auto& n : tau_columns(model)) csv << ',' << n;
    csv << '\n';
  }
  auto row = [&] {
    csv << s.t;
    for (int i = 0; i < model.nq(); ++i) csv << ',' << s.q(i);
    for (int i = 0; i < model.nv(); ++i) csv << ',' << s.eta(i);
    for (int i = 0; i < model.nv(); ++i) csv << ',' << data.tau_applied(i);
    csv << '\n';
  };
  const double E0 =
      plant::kinetic_energy(model, data, s.q, s.eta) + plant::potential_energy(model, data, s.q);
  const long steps = std::lround(job.duration / job.dt);
  plant::saturate(model, tau, data.tau_applied);
  if (trace) row();
  const auto t0 = std::chrono::steady_clock::now();
  bool finite = true;
  long done = 0;
  for (long k = 0; k < steps; ++k) {
    plant::step(model, data, job.integrator, job.dt, s, tau);
    ++done;
    if (!s.q.allFinite() || !s.eta.allFinite()) {
      finite = false;
      break;
    }
    if (trace) row();
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (trace) write_file_atomically(trace_path, csv.str());
  const double E1 = finite ? plant::kinetic_energy(model, data, s.q, s.eta) +
                                 plant::potential_energy(model, data, s.q)
                           : NAN;
  const Eigen::Vector3d ee =
      finite ? Eigen::Vector3d(plant::end_effector_pose_world(model, s.q).translation())
             : Eigen::Vector3d::Constant(NAN);
  json out = {{"plant", model.description().name},
              {"steps", done},
              {"duration_s", s.t},
              {"finite", finite},
              {"integrator", plant::to_string(job.integrator)},
              {"wall_time_s", wall},
              {"us_per_step", 1e6 * wall / std::max<long>(1, done)},
              {"energy_initial_J", E0},
              {"energy_final_J", E1},
              {"end_effector_world_m", {ee.x(), ee.y(), ee.z()}}};
  json qf = json::object(), vf = json::object();
  for (int i = 0; i < model.nq(); ++i) qf[model.q_names()[static_cast<size_t>(i)]] = s.q(i);
  for (int i = 0; i < model.nv(); ++i) vf[model.v_names()[static_cast<size_t>(i)]] = s.eta(i);
  out["final_q"] = qf;
  out["final_eta"] = vf;
  if (trace) out["trace"] = trace_path;
  if (json_output) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << "simulated " << model.description().name << " for " << s.t << " s (" << done
              << " steps of " << job.dt << " s, " << plant::to_string(job.integrator) << ") in "
              << wall << " s\n"
              << "  final base pose: x = " << (model.fixed_base() ? 0.0 : s.q(0))
              << " m, y = " << (model.fixed_base() ? 0.0 : s.q(1))
              << " m, phi = " << (model.fixed_base() ? 0.0 : s.q(2)) << " rad\n"
              << "  end effector (world): [" << ee.x() << ", " << ee.y() << ", " << ee.z()
              << "] m\n"
              << "  energy: " << E0 << " J -> " << E1 << " J\n";
    if (trace) std::cout << "  trace written to " << trace_path << "\n";
  }
  return finite ? 0 : 3;
}

}  // namespace tuner_cli
