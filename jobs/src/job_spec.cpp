// JobSpec: conversion of a validated job into typed structs, and back ("as resolved").
#include "jobs/job_spec.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <utility>

#include "common/hash.hpp"
#include "controllers/gain_file.hpp"
#include "plant/model_json.hpp"
#include "plant/urdf.hpp"

namespace jobs {

using json = nlohmann::json;

namespace {

const json kEmpty = json::object();

const json& sub(const json& j, const char* key) {
  if (!j.is_object()) return kEmpty;
  auto it = j.find(key);
  return it == j.end() ? kEmpty : *it;
}

double num(const json& j, const char* key, double fallback) {
  const json& v = sub(j, key);
  return v.is_number() ? v.get<double>() : fallback;
}

int integer(const json& j, const char* key, int fallback) {
  const json& v = sub(j, key);
  return v.is_number_integer() ? v.get<int>() : fallback;
}

bool boolean(const json& j, const char* key, bool fallback) {
  const json& v = sub(j, key);
  return v.is_boolean() ? v.get<bool>() : fallback;
}

std::string str(const json& j, const char* key, const std::string& fallback) {
  const json& v = sub(j, key);
  return v.is_string() ? v.get<std::string>() : fallback;
}

bool has(const json& j, const char* key) {
  return j.is_object() && j.contains(key);
}

Eigen::Vector2d vec2(const json& j, const char* key, const Eigen::Vector2d& fallback) {
  const json& v = sub(j, key);
  if (!v.is_array() || v.size() != 2) return fallback;
  return {v[0].get<double>(), v[1].get<double>()};
}

Eigen::Vector3d vec3(const json& j, const char* key, const Eigen::Vector3d& fallback) {
  const json& v = sub(j, key);
  if (!v.is_array() || v.size() != 3) return fallback;
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

json to_json(const Eigen::Vector2d& v) {
  return json::array({v.x(), v.y()});
}
json to_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

// --- controller ----------------------------------------------------------------------------

ControllerSpec resolve_controller(const json& c, const std::string& default_type,
                                  const plant::Model& model, double control_period, bool tuning) {
  ControllerSpec spec;
  spec.type = str(c, "type", default_type);
  spec.settings = has(c, "settings") ? c["settings"] : json::object();
  const auto infos =
      parameter_infos(spec.type, model, controller_settings(spec.settings, control_period));
  const json& overrides = sub(c, "parameters");
  const json& tune = sub(c, "tune");
  std::set<std::string> tune_set;
  if (tune.is_array()) {
    for (const auto& t : tune) tune_set.insert(t.get<std::string>());
  }
  for (const auto& info : infos) {
    ParameterSpec p{info.name,      info.unit, info.default_value, info.lower, info.upper,
                    info.log_scale, false};
    bool fixed = false;
    if (overrides.is_object() && overrides.contains(info.name)) {
      const json& o = overrides[info.name];
      if (o.is_number()) {
        p.value = o.get<double>();
        fixed = true;
      } else {
        p.lower = num(o, "lower", p.lower);
        p.upper = num(o, "upper", p.upper);
        p.log_scale = boolean(o, "log_scale", p.log_scale);
        p.value = num(o, "value", p.value);
      }
    }
    if (tuning) p.tuned = tune.is_array() ? tune_set.count(info.name) > 0 : !fixed;
    spec.parameters.push_back(p);
  }
  return spec;
}

json controller_to_json(const ControllerSpec& c, bool tuning) {
  json j;
  j["type"] = c.type;
  // Every structure setting explicit (the control period does not appear in the settings).
  j["settings"] = controllers::controller_settings_json(controller_settings(c.settings, 1e-3));
  json params = json::object();
  for (const auto& p : c.parameters) {
    if (tuning) {
      // A fixed value may lie outside the default box (a log-scaled gain accepts any value
      // > 0, a PID's integral or derivative gain also 0): the box written for it includes the
      // value, linear when it starts at 0, so the resolved job validates.
      const double lo = p.tuned ? p.lower : std::min(p.lower, p.value);
      const double hi = p.tuned ? p.upper : std::max(p.upper, p.value);
      params[p.name] = {
          {"lower", lo}, {"upper", hi}, {"log_scale", p.log_scale && lo > 0.0}, {"value", p.value}};
    } else {
      params[p.name] = p.value;
    }
  }
  j["parameters"] = params;
  // "tune" must not be empty: a controller without parameters ("none", "constant") omits it.
  if (tuning && !c.tune().empty()) j["tune"] = c.tune();
  return j;
}

// --- scenarios -----------------------------------------------------------------------------

plant::Wind::Profile wind_profile(const std::string& s) {
  if (s == "constant") return plant::Wind::Profile::kConstant;
  if (s == "sine") return plant::Wind::Profile::kSine;
  if (s == "random") return plant::Wind::Profile::kRandom;
  return plant::Wind::Profile::kOneMinusCosine;
}

std::string to_string(plant::Wind::Profile p) {
  switch (p) {
    case plant::Wind::Profile::kConstant:
      return "constant";
    case plant::Wind::Profile::kSine:
      return "sine";
    case plant::Wind::Profile::kRandom:
      return "random";
    case plant::Wind::Profile::kOneMinusCosine:
      break;
  }
  return "one_minus_cosine";
}

// Actuation / sensing: the given fields of `j` over `base` (the job's, or the defaults); a
// "preset" replaces the base first ("typical" or "ideal").
plant::Actuation parse_actuation(const json& j, plant::Actuation a) {
  if (has(j, "preset"))
    a = str(j, "preset", "typical") == "ideal" ? plant::Actuation{} : plant::Actuation::typical();
  for (auto [name, spec] :
       {std::pair<const char*, plant::ActuatorSpec*>{"wheels", &a.wheels}, {"joints", &a.joints}}) {
    const json& g = sub(j, name);
    spec->time_constant = num(g, "time_constant", spec->time_constant);
    spec->delay = integer(g, "delay", spec->delay);
    spec->rate_limit = num(g, "rate_limit", spec->rate_limit);
  }
  return a;
}

plant::Sensing parse_sensing(const json& j, plant::Sensing s) {
  if (has(j, "preset"))
    s = str(j, "preset", "typical") == "ideal" ? plant::Sensing{} : plant::Sensing::typical();
  for (auto [name, spec] :
       {std::pair<const char*, plant::SensorSpec*>{"wheels", &s.wheels}, {"joints", &s.joints}}) {
    const json& g = sub(j, name);
    spec->delay = integer(g, "delay", spec->delay);
    spec->counts_per_revolution = num(g, "counts_per_revolution", spec->counts_per_revolution);
  }
  if (has(j, "predict_delay")) s.predict_delay = j["predict_delay"].get<bool>();
  return s;
}

json actuation_json(const plant::Actuation& a) {
  json j;
  for (auto [name, spec] : {std::pair<const char*, const plant::ActuatorSpec*>{"wheels", &a.wheels},
                            {"joints", &a.joints}}) {
    j[name] = {{"time_constant", spec->time_constant}, {"delay", spec->delay}};
    if (std::isfinite(spec->rate_limit)) j[name]["rate_limit"] = spec->rate_limit;
  }
  return j;
}

json sensing_json(const plant::Sensing& s) {
  json j;
  for (auto [name, spec] : {std::pair<const char*, const plant::SensorSpec*>{"wheels", &s.wheels},
                            {"joints", &s.joints}})
    j[name] = {{"delay", spec->delay}, {"counts_per_revolution", spec->counts_per_revolution}};
  j["predict_delay"] = s.predict_delay;
  return j;
}

ScenarioSpec parse_scenario(const json& s, const plant::Actuation& actuation,
                            const plant::Sensing& sensing) {
  ScenarioSpec sc;
  sc.actuation = parse_actuation(sub(s, "actuation"), actuation);
  sc.sensing = parse_sensing(sub(s, "sensing"), sensing);
  sc.name = str(s, "name", "nominal");
  plant::Environment& env = sc.environment;
  if (has(s, "wind")) {
    const json& w = s["wind"];
    env.has_wind = true;
    env.wind.mean_speed = num(w, "speed", 5.0);
    env.wind.direction = num(w, "direction", env.wind.direction);
    env.wind.profile = wind_profile(str(w, "profile", "one_minus_cosine"));
    env.wind.gust_amplitude = num(w, "gust_amplitude", env.wind.gust_amplitude);
    env.wind.gust_period = num(w, "gust_period", env.wind.gust_period);
    env.wind.gust_start = num(w, "gust_start", env.wind.gust_start);
  }
  if (has(s, "surface")) {
    const json& f = s["surface"];
    env.has_surface = true;
    if (f.is_string()) {
      env.surface = plant::SurfaceMap::seed_tile_carpet_sand();
    } else {
      env.surface.origin = vec2(f, "origin", Eigen::Vector2d::Zero());
      const Eigen::Vector2d d = vec2(f, "direction", Eigen::Vector2d::UnitX());
      env.surface.direction = d / d.norm();
      const json& segs = sub(f, "segments");
      for (size_t i = 0; i < segs.size(); ++i) {
        const json& g = segs[i];
        plant::Surface seg;
        seg.name = str(g, "name", "segment" + std::to_string(i));
        seg.start = num(g, "start", 0.0);
        seg.end = num(g, "end", 0.0);
        seg.rolling_resistance = num(g, "rolling_resistance", 0.0);
        seg.viscous = num(g, "viscous", 0.0);
        env.surface.surfaces.push_back(seg);
      }
    }
  }
  env.end_effector_force = vec3(s, "end_effector_force", Eigen::Vector3d::Zero());
  if (has(s, "payload")) {
    sc.has_payload = true;
    sc.payload.mass = num(s["payload"], "mass", 0.3);
    sc.payload.offset = vec3(s["payload"], "offset", Eigen::Vector3d::Zero());
  }
  const json& n = sub(s, "sensor_noise");
  sc.sensor_noise.position = num(n, "position", 0.0);
  sc.sensor_noise.heading = num(n, "heading", 0.0);
  sc.sensor_noise.wheel_angle = num(n, "wheel_angle", 0.0);
  sc.sensor_noise.joint_angle = num(n, "joint_angle", 0.0);
  sc.sensor_noise.wheel_rate = num(n, "wheel_rate", 0.0);
  sc.sensor_noise.joint_rate = num(n, "joint_rate", 0.0);
  const json& v = sub(s, "variations");
  sc.variations.mass_scale = num(v, "mass_scale", 1.0);
  sc.variations.inertia_scale = num(v, "inertia_scale", 1.0);
  sc.variations.friction_scale = num(v, "friction_scale", 1.0);
  sc.variations.traction_scale = num(v, "traction_scale", 1.0);
  if (has(s, "seed")) sc.seed = s["seed"].get<std::uint64_t>();
  sc.draws = integer(s, "draws", 1);
  return sc;
}

json scenario_to_json(const ScenarioSpec& sc) {
  json j;
  j["name"] = sc.name;
  const plant::Environment& env = sc.environment;
  if (env.has_wind) {
    j["wind"] = {
        {"speed", env.wind.mean_speed},           {"direction", env.wind.direction},
        {"profile", to_string(env.wind.profile)}, {"gust_amplitude", env.wind.gust_amplitude},
        {"gust_period", env.wind.gust_period},    {"gust_start", env.wind.gust_start}};
  }
  if (env.has_surface) {
    json segs = json::array();
    for (const auto& s : env.surface.surfaces) {
      segs.push_back({{"name", s.name},
                      {"start", s.start},
                      {"end", s.end},
                      {"rolling_resistance", s.rolling_resistance},
                      {"viscous", s.viscous}});
    }
    j["surface"] = {{"direction", to_json(env.surface.direction)},
                    {"origin", to_json(env.surface.origin)},
                    {"segments", segs}};
  }
  if (sc.has_payload) {
    j["payload"] = {{"mass", sc.payload.mass}, {"offset", to_json(sc.payload.offset)}};
  }
  const plant::SensorNoise& n = sc.sensor_noise;
  j["sensor_noise"] = {{"position", n.position},       {"heading", n.heading},
                       {"wheel_angle", n.wheel_angle}, {"joint_angle", n.joint_angle},
                       {"wheel_rate", n.wheel_rate},   {"joint_rate", n.joint_rate}};
  j["actuation"] = actuation_json(sc.actuation);
  j["sensing"] = sensing_json(sc.sensing);
  j["variations"] = {{"mass_scale", sc.variations.mass_scale},
                     {"inertia_scale", sc.variations.inertia_scale},
                     {"friction_scale", sc.variations.friction_scale},
                     {"traction_scale", sc.variations.traction_scale}};
  j["end_effector_force"] = to_json(env.end_effector_force);
  if (sc.seed) j["seed"] = *sc.seed;
  j["draws"] = sc.draws;
  return j;
}

// --- optimizers ----------------------------------------------------------------------------

json optimizer_defaults(const std::string& type) {
  if (type == "pso") {
    return {{"population", 100},
            {"iterations", 200},
            {"c1", 2.0},
            {"c2", 2.0},
            {"w_max", 0.9},
            {"w_min", 0.4},
            {"inertia_form", "seed_eq9"},
            {"velocity_clamp", 0.2},
            {"boundary", "clamp"},
            {"prune", true}};
  }
  if (type == "nlopt") return {{"xtol_rel", 0.0}, {"ftol_rel", 0.0}};
  if (type == "ssa") {
    return {{"population", 100},
            {"iterations", 200},
            {"producer_fraction", 0.2},
            {"scout_fraction", 0.1},
            {"safety_threshold", 0.8}};
  }
  // pagmo2 (tuner/pagmo_optimizer.hpp); `iterations` stays unset: the budget decides.
  if (type == "cmaes" || type == "xnes") return {{"population", 20}, {"sigma0", 0.2}};
  if (type == "sade") return {{"population", 20}};
  if (type == "pagmo_pso") {
    return {{"population", 30}, {"omega", 0.7298}, {"eta1", 2.05},     {"eta2", 2.05},
            {"max_vel", 0.5},   {"variant", 5},    {"neighb_type", 2}, {"neighb_param", 4}};
  }
  return {{"batch", 100}};
}

OptimizerSpec parse_optimizer(const json& o) {
  OptimizerSpec spec;
  spec.type = str(o, "type", "pso");
  spec.options = optimizer_defaults(spec.type);
  for (auto it = o.begin(); it != o.end(); ++it) {
    if (it.key() != "type" && it.key() != "name") spec.options[it.key()] = *it;
  }
  spec.algorithm = str(spec.options, "algorithm", "");
  spec.name = str(o, "name", spec.type == "nlopt" ? spec.algorithm : spec.type);
  if (spec.type == "random") {
    spec.population = integer(spec.options, "batch", 100);
  } else if (spec.type == "pso" || spec.type == "ssa") {
    spec.population = integer(spec.options, "population", 100);
    spec.iterations = integer(spec.options, "iterations", 200);
  } else if (spec.type != "nlopt") {
    spec.population = integer(spec.options, "population", 20);
    spec.iterations = integer(spec.options, "iterations", 0);
  }
  return spec;
}

std::string to_string(ObjectiveSpec::Aggregation a) {
  switch (a) {
    case ObjectiveSpec::Aggregation::kWorst:
      return "worst";
    case ObjectiveSpec::Aggregation::kCvar:
      return "cvar";
    case ObjectiveSpec::Aggregation::kMean:
      break;
  }
  return "mean";
}

std::string to_string(RbfFitSpec::Mode m) {
  switch (m) {
    case RbfFitSpec::Mode::kFinal:
      return "final";
    case RbfFitSpec::Mode::kEveryEvaluation:
      return "every_evaluation";
    case RbfFitSpec::Mode::kNone:
      break;
  }
  return "none";
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::vector<std::string> ControllerSpec::tune() const {
  std::vector<std::string> out;
  for (const auto& p : parameters) {
    if (p.tuned) out.push_back(p.name);
  }
  return out;
}

std::vector<double> ControllerSpec::values() const {
  std::vector<double> out;
  for (const auto& p : parameters) out.push_back(p.value);
  return out;
}

int SimulationSpec::substeps() const {
  return std::max(1, static_cast<int>(std::lround(control_period / dt)));
}

controllers::ControllerSettings controller_settings(const json& s, double control_period) {
  return controllers::parse_controller_settings(s, control_period);
}

std::vector<controllers::ParamInfo> parameter_infos(const std::string& type,
                                                    const plant::Model& nominal,
                                                    const controllers::ControllerSettings& s) {
  return controllers::make_controller(type, nominal, s)->parameters();
}

JobSpec parse(const json& job, const std::string& file) {
  std::vector<JobIssue> issues = validate(job, file);
  if (!issues.empty()) throw JobError(file, std::move(issues));

  JobSpec spec;
  spec.name = str(job, "name", spec.name);
  spec.description = str(job, "description", "");
  std::vector<plant::ModelIssue> plant_issues;
  spec.plant = plant::description_from_job_json(sub(job, "plant"), "/plant", file, &plant_issues);
  const plant::Model model(spec.plant);

  const json& sim = sub(job, "simulation");
  SimulationSpec& s = spec.simulation;
  s.dt = num(sim, "dt", s.dt);
  s.control_period = num(sim, "control_period", s.control_period);
  s.duration = num(sim, "duration", s.duration);
  s.integrator = plant::integrator_from_string(str(sim, "integrator", "rk4"));
  s.velocity_filter_hz = num(sim, "velocity_filter_hz", s.velocity_filter_hz);
  s.pose_filter_hz = num(sim, "pose_filter_hz", s.pose_filter_hz);
  const json& es = sub(sim, "early_stop");
  s.early_stop.max_base_error = num(es, "max_base_error", s.early_stop.max_base_error);
  s.early_stop.max_joint_error = num(es, "max_joint_error", s.early_stop.max_joint_error);
  s.early_stop.max_velocity = num(es, "max_velocity", s.early_stop.max_velocity);
  s.early_stop.max_saturation_time =
      num(es, "max_saturation_time", s.early_stop.max_saturation_time);

  const json& ref = sub(job, "reference");
  const json& base = sub(ref, "base");
  plant::BaseReference& b = spec.reference.base;
  b.kind = plant::base_reference_kind_from_string(str(base, "type", "straight"));
  b.speed = num(base, "speed", 0.5);
  b.radius = num(base, "radius", 1.0);
  b.heading = num(base, "heading", 0.0);
  b.start = vec2(base, "start", Eigen::Vector2d::Zero());
  b.length = num(base, "length", std::numeric_limits<double>::infinity());
  b.start_profile = plant::base_start_from_string(str(base, "start_profile", "ramp"));
  b.max_acceleration = num(base, "max_acceleration", b.max_acceleration);
  b.max_jerk = num(base, "max_jerk", b.max_jerk);
  const json& arm = sub(ref, "arm");
  plant::ArmTask& a = spec.reference.arm;
  a.kind = str(arm, "type", "hold") == "circle" ? plant::ArmTask::Kind::kCircle
                                                : plant::ArmTask::Kind::kHold;
  a.centre = vec3(arm, "centre", a.centre);
  a.radius = num(arm, "radius", a.radius);
  a.period = num(arm, "period", a.period);
  if (has(arm, "initial_guess")) {
    spec.reference.arm_initial_guess = arm["initial_guess"].get<std::vector<double>>();
  }

  spec.controller =
      resolve_controller(sub(job, "controller"), "fosmc", model, s.control_period, true);

  spec.actuation = parse_actuation(sub(job, "actuation"), plant::Actuation::typical());
  spec.sensing = parse_sensing(sub(job, "sensing"), plant::Sensing::typical());
  if (has(job, "scenarios")) {
    for (const auto& sc : job["scenarios"])
      spec.scenarios.push_back(parse_scenario(sc, spec.actuation, spec.sensing));
  } else {
    spec.scenarios.push_back(
        parse_scenario(json{{"name", "nominal"}}, spec.actuation, spec.sensing));
  }
  if (has(job, "validation_scenarios")) {
    for (const auto& sc : job["validation_scenarios"]) {
      spec.validation_scenarios.push_back(parse_scenario(sc, spec.actuation, spec.sensing));
    }
  }

  const json& obj = sub(job, "objective");
  ObjectiveSpec& o = spec.objective;
  if (has(obj, "terms")) {
    for (const auto& t : obj["terms"]) {
      o.terms.push_back({str(t, "metric", ""), num(t, "weight", 1.0),
                         num(t, "floor", std::numeric_limits<double>::quiet_NaN())});
    }
  } else {
    o.terms = {{"joint_rmse", 1.0}, {"lateral_rmse", 1.0}};
  }
  o.normalise = str(obj, "normalise", "reference_controller") == "none"
                    ? ObjectiveSpec::Normalise::kNone
                    : ObjectiveSpec::Normalise::kReferenceController;
  o.reference_controller =
      resolve_controller(sub(obj, "reference_controller"), "pid", model, s.control_period, false);
  const std::string agg = str(obj, "aggregation", "mean");
  o.aggregation = agg == "worst"  ? ObjectiveSpec::Aggregation::kWorst
                  : agg == "cvar" ? ObjectiveSpec::Aggregation::kCvar
                                  : ObjectiveSpec::Aggregation::kMean;
  o.cvar_level = num(obj, "cvar_level", o.cvar_level);
  const json& pen = sub(obj, "penalties");
  for (auto [name, p] : {std::pair<const char*, Penalty*>{"chattering", &o.chattering},
                         {"saturation", &o.saturation},
                         {"reversal", &o.reversal}}) {
    p->threshold = num(sub(pen, name), "threshold", p->threshold);
    p->weight = num(sub(pen, name), "weight", p->weight);
  }
  const json& fl = sub(obj, "floors");
  o.floors.length = num(fl, "length", o.floors.length);
  o.floors.angle = num(fl, "angle", o.floors.angle);
  o.floors.time = num(fl, "time", o.floors.time);
  o.floors.torque = num(fl, "torque", o.floors.torque);
  o.floors.percent = num(fl, "percent", o.floors.percent);
  o.floors.fraction = num(fl, "fraction", o.floors.fraction);
  o.failure_penalty = num(obj, "failure_penalty", o.failure_penalty);

  if (has(job, "optimizers")) {
    for (const auto& op : job["optimizers"]) spec.optimizers.push_back(parse_optimizer(op));
  } else {
    spec.optimizers.push_back(parse_optimizer(json{{"type", "pso"}}));
  }

  const json& budget = sub(job, "budget");
  if (has(budget, "evaluations"))
    spec.budget.evaluations = budget["evaluations"].get<std::int64_t>();
  if (has(budget, "wall_time_s")) spec.budget.wall_time_s = budget["wall_time_s"].get<double>();
  if (has(job, "seeds")) spec.seeds = job["seeds"].get<std::vector<std::uint64_t>>();

  const json& fit = sub(job, "rbf_fit");
  const std::string mode = str(fit, "mode", "none");
  spec.rbf_fit.mode = mode == "final"              ? RbfFitSpec::Mode::kFinal
                      : mode == "every_evaluation" ? RbfFitSpec::Mode::kEveryEvaluation
                                                   : RbfFitSpec::Mode::kNone;
  spec.rbf_fit.loss = str(fit, "loss", spec.rbf_fit.loss);
  spec.rbf_fit.loss_scale = num(fit, "loss_scale", spec.rbf_fit.loss_scale);
  spec.rbf_fit.fit_centres = boolean(fit, "fit_centres", false);
  spec.rbf_fit.fit_widths = boolean(fit, "fit_widths", false);
  spec.rbf_fit.l2 = num(fit, "l2", 0.0);

  spec.threads = integer(job, "threads", 0);

  const json& limits = sub(job, "limits");
  spec.limits.memory_mib = has(limits, "memory_mib") ? limits["memory_mib"].get<std::int64_t>()
                                                     : default_memory_limit_mib();
  spec.limits.plant_steps = num(limits, "plant_steps", spec.limits.plant_steps);

  const json& out = sub(job, "outputs");
  spec.outputs.dir = str(out, "dir", spec.outputs.dir);
  if (has(out, "gain_formats")) {
    spec.outputs.gain_formats = out["gain_formats"].get<std::vector<std::string>>();
  }
  spec.outputs.report = boolean(out, "report", true);
  spec.outputs.trace = boolean(out, "trace", false);
  return spec;
}

json resolved_json(const JobSpec& spec) {
  json j;
  j["name"] = spec.name;
  j["description"] = spec.description;
  j["plant"] = plant::description_to_json(spec.plant);

  const plant::BaseReference& b = spec.reference.base;
  json base = {{"type", plant::to_string(b.kind)},
               {"speed", b.speed},
               {"radius", b.radius},
               {"heading", b.heading},
               {"start", to_json(b.start)},
               {"start_profile", plant::to_string(b.start_profile)},
               {"max_acceleration", b.max_acceleration},
               {"max_jerk", b.max_jerk}};
  if (std::isfinite(b.length)) base["length"] = b.length;
  const plant::ArmTask& a = spec.reference.arm;
  json arm = {{"type", a.kind == plant::ArmTask::Kind::kCircle ? "circle" : "hold"},
              {"centre", to_json(a.centre)},
              {"radius", a.radius},
              {"period", a.period}};
  if (!spec.reference.arm_initial_guess.empty()) {
    arm["initial_guess"] = spec.reference.arm_initial_guess;
  }
  j["reference"] = {{"base", base}, {"arm", arm}};

  j["controller"] = controller_to_json(spec.controller, true);
  j["actuation"] = actuation_json(spec.actuation);
  j["sensing"] = sensing_json(spec.sensing);
  j["scenarios"] = json::array();
  for (const auto& s : spec.scenarios) j["scenarios"].push_back(scenario_to_json(s));
  j["validation_scenarios"] = json::array();
  for (const auto& s : spec.validation_scenarios) {
    j["validation_scenarios"].push_back(scenario_to_json(s));
  }

  const ObjectiveSpec& o = spec.objective;
  json terms = json::array();
  for (const auto& t : o.terms) {
    terms.push_back({{"metric", t.metric}, {"weight", t.weight}});
    if (std::isfinite(t.floor)) terms.back()["floor"] = t.floor;
  }
  j["objective"] = {
      {"terms", terms},
      {"normalise",
       o.normalise == ObjectiveSpec::Normalise::kNone ? "none" : "reference_controller"},
      {"reference_controller", controller_to_json(o.reference_controller, false)},
      {"aggregation", to_string(o.aggregation)},
      {"cvar_level", o.cvar_level},
      {"penalties",
       {{"chattering", {{"threshold", o.chattering.threshold}, {"weight", o.chattering.weight}}},
        {"saturation", {{"threshold", o.saturation.threshold}, {"weight", o.saturation.weight}}},
        {"reversal", {{"threshold", o.reversal.threshold}, {"weight", o.reversal.weight}}}}},
      {"floors",
       {{"length", o.floors.length},
        {"angle", o.floors.angle},
        {"time", o.floors.time},
        {"torque", o.floors.torque},
        {"percent", o.floors.percent},
        {"fraction", o.floors.fraction}}},
      {"failure_penalty", o.failure_penalty}};

  j["optimizers"] = json::array();
  for (const auto& op : spec.optimizers) {
    json x = op.options;
    x["type"] = op.type;
    x["name"] = op.name;
    j["optimizers"].push_back(x);
  }
  j["budget"] = {{"evaluations", spec.budget.evaluations}};
  if (spec.budget.wall_time_s) j["budget"]["wall_time_s"] = *spec.budget.wall_time_s;
  j["seeds"] = spec.seeds;

  const SimulationSpec& s = spec.simulation;
  j["simulation"] = {{"dt", s.dt},
                     {"control_period", s.control_period},
                     {"duration", s.duration},
                     {"integrator", plant::to_string(s.integrator)},
                     {"velocity_filter_hz", s.velocity_filter_hz},
                     {"early_stop",
                      {{"max_base_error", s.early_stop.max_base_error},
                       {"max_joint_error", s.early_stop.max_joint_error},
                       {"max_velocity", s.early_stop.max_velocity},
                       {"max_saturation_time", s.early_stop.max_saturation_time}}}};
  // Written only when set: the resolved job (and its hash) of a job without it is unchanged.
  if (s.pose_filter_hz != 0.0) j["simulation"]["pose_filter_hz"] = s.pose_filter_hz;
  j["rbf_fit"] = {
      {"mode", to_string(spec.rbf_fit.mode)},  {"loss", spec.rbf_fit.loss},
      {"loss_scale", spec.rbf_fit.loss_scale}, {"fit_centres", spec.rbf_fit.fit_centres},
      {"fit_widths", spec.rbf_fit.fit_widths}, {"l2", spec.rbf_fit.l2}};
  j["threads"] = spec.threads;
  j["limits"] = {{"memory_mib", spec.limits.memory_mib}, {"plant_steps", spec.limits.plant_steps}};
  j["outputs"] = {{"dir", spec.outputs.dir},
                  {"gain_formats", spec.outputs.gain_formats},
                  {"report", spec.outputs.report},
                  {"trace", spec.outputs.trace}};
  return j;
}

std::int64_t default_memory_limit_mib() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGESIZE);
  const double half_mib =
      pages > 0 && page > 0
          ? static_cast<double>(pages) * static_cast<double>(page) / 2.0 / (1024.0 * 1024.0)
          : 0.0;
  return std::max<std::int64_t>(4096, static_cast<std::int64_t>(half_mib));
}

std::string job_hash(const JobSpec& spec) {
  // The caps decide whether a job runs, not its numbers; the mount rotation is the exact
  // form of the rpy angles beside it. Both are left out, so that the hash of a job (and the
  // checkpoints keyed by it) does not change with fields that add no information.
  json j = resolved_json(spec);
  j.erase("limits");
  const json::json_pointer rotation("/plant/arm/mount/rotation");
  if (j.contains(rotation)) j["plant"]["arm"]["mount"].erase("rotation");
  return common::fnv1a64_hex(j.dump());
}

}  // namespace jobs
