#include "job_problem.hpp"

namespace tuner_cli {

tuner::Scenario scenario_from_job(const jobs::ScenarioSpec& s, const plant::Actuation& job_drives,
                                  const std::string& pointer, std::vector<jobs::JobIssue>* issues) {
  tuner::Scenario out;
  out.name = s.name;
  out.env = s.environment;
  out.noise = s.sensor_noise;
  out.actuation = s.actuation;
  out.own_drives = !(s.actuation == job_drives);
  out.sensing = s.sensing;
  if (s.has_payload) {
    out.payload_mass = s.payload.mass;
    out.payload_offset = s.payload.offset;
  }
  out.chassis_mass_scale = s.variations.mass_scale;
  out.link_mass_scale = s.variations.mass_scale;
  out.friction_scale = s.variations.friction_scale;
  out.traction_scale = s.variations.traction_scale;
  if (s.variations.inertia_scale != 1.0)
    issues->push_back({pointer + "/variations/inertia_scale",
                       "inertia variations separate from mass are not supported yet: mass_scale "
                       "scales masses and "
                       "inertias together; leave inertia_scale at 1"});
  out.noise_seed = s.seed.value_or(0);
  return out;
}

void append_draws(const tuner::Scenario& s, int place, int draws,
                  std::vector<tuner::Scenario>* out) {
  for (int k = 1; k <= draws; ++k) {
    tuner::Scenario d = s;
    if (k > 1) d.name += "#" + std::to_string(k);
    d.weight = 1.0 / draws;
    d.stream_index = place;
    d.draw = k - 1;
    out->push_back(std::move(d));
  }
}

tuner::TuningProblem problem_from_job(const jobs::JobSpec& job, const std::string& file) {
  std::vector<jobs::JobIssue> issues;
  tuner::TuningProblem p;
  p.plant = job.plant;
  p.controller_type = job.controller.type;
  p.controller_settings =
      jobs::controller_settings(job.controller.settings, job.simulation.control_period);
  p.base_params.values = job.controller.values();
  p.tuned = job.controller.tune();
  for (const auto& ps : job.controller.parameters)
    if (ps.tuned) p.bounds.push_back({ps.name, ps.lower, ps.upper, ps.log_scale});
  p.scenarios.clear();
  for (size_t i = 0; i < job.scenarios.size(); ++i)
    append_draws(scenario_from_job(job.scenarios[i], job.actuation,
                                   "/scenarios/" + std::to_string(i), &issues),
                 static_cast<int>(i), job.scenarios[i].draws, &p.scenarios);
  for (size_t i = 0; i < job.validation_scenarios.size(); ++i)
    append_draws(scenario_from_job(job.validation_scenarios[i], job.actuation,
                                   "/validation_scenarios/" + std::to_string(i), &issues),
                 static_cast<int>(i), job.validation_scenarios[i].draws, &p.validation);
  p.reference.base = job.reference.base;
  p.reference.arm = job.reference.arm;
  if (!job.reference.arm_initial_guess.empty())
    p.reference.arm_ik_guess = Eigen::Map<const Eigen::VectorXd>(
        job.reference.arm_initial_guess.data(),
        static_cast<Eigen::Index>(job.reference.arm_initial_guess.size()));
  const jobs::SimulationSpec& sim = job.simulation;
  p.simulation.dt = sim.dt;
  p.simulation.control_period = sim.control_period;
  p.simulation.duration = sim.duration;
  p.simulation.integrator = sim.integrator;
  p.simulation.velocity_filter_hz = sim.velocity_filter_hz;
  p.simulation.pose_filter_hz = sim.pose_filter_hz;
  p.simulation.max_base_error = sim.early_stop.max_base_error;
  p.simulation.max_joint_error = sim.early_stop.max_joint_error;
  p.simulation.max_velocity = sim.early_stop.max_velocity;
  p.simulation.max_saturation_time = sim.early_stop.max_saturation_time;
  const jobs::ObjectiveSpec& o = job.objective;
  p.objective.terms.clear();
  for (const auto& t : o.terms) p.objective.terms.push_back({t.metric, t.weight, t.floor});
  p.objective.normalise = o.normalise == jobs::ObjectiveSpec::Normalise::kReferenceController;
  p.objective.aggregation =
      o.aggregation == jobs::ObjectiveSpec::Aggregation::kMean    ? tuner::Aggregation::kMean
      : o.aggregation == jobs::ObjectiveSpec::Aggregation::kWorst ? tuner::Aggregation::kWorst
                                                                  : tuner::Aggregation::kCvar;
  p.objective.cvar_level = o.cvar_level;
  auto hinge = [](const jobs::Penalty& q) {
    return q.weight > 0 ? tuner::HingePenalty{q.threshold, q.weight} : tuner::HingePenalty{};
  };
  p.objective.chattering = hinge(o.chattering);
  p.objective.saturation = hinge(o.saturation);
  p.objective.reversal = hinge(o.reversal);
  p.objective.floors = {o.floors.length, o.floors.angle,   o.floors.time,
                        o.floors.torque, o.floors.percent, o.floors.fraction};
  p.objective.failure_penalty = o.failure_penalty;
  p.reference_controller_type = o.reference_controller.type;
  p.reference_controller_settings =
      jobs::controller_settings(o.reference_controller.settings, job.simulation.control_period);
  switch (job.rbf_fit.mode) {
    case jobs::RbfFitSpec::Mode::kNone:
      p.rbf_fit = tuner::RbfFitMode::kNone;
      break;
    case jobs::RbfFitSpec::Mode::kFinal:
      p.rbf_fit = tuner::RbfFitMode::kFinal;
      break;
    case jobs::RbfFitSpec::Mode::kEveryEvaluation:
      p.rbf_fit = tuner::RbfFitMode::kEveryEvaluation;
      break;
  }
  const std::string& loss = job.rbf_fit.loss;
  p.rbf_fit_options.loss = loss == "huber"        ? tuner::RbfFitOptions::Loss::kHuber
                           : loss == "cauchy"     ? tuner::RbfFitOptions::Loss::kCauchy
                           : loss == "soft_l_one" ? tuner::RbfFitOptions::Loss::kSoftLOne
                                                  : tuner::RbfFitOptions::Loss::kSquared;
  p.rbf_fit_options.loss_scale = job.rbf_fit.loss_scale;
  p.rbf_fit_options.fit_centres = job.rbf_fit.fit_centres;
  p.rbf_fit_options.fit_widths = job.rbf_fit.fit_widths;
  p.rbf_fit_options.l2_regularisation = job.rbf_fit.l2;
  if (job.rbf_fit.mode != jobs::RbfFitSpec::Mode::kNone && !p.controller_settings.rbf.enabled)
    issues.push_back({"/rbf_fit/mode",
                      "fitting RBF weights needs a controller with an RBF network "
                      "(controller.settings.rbf: true)"});
  p.job_seed = 0;  // draws are keyed by the run's seed (run index), see run.cpp
  if (!issues.empty()) throw jobs::JobError(file, issues);
  return p;
}

}  // namespace tuner_cli
