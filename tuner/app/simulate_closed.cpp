// Closed-loop `tuner simulate`: one rollout of the job's controller on one scenario, the trace
// as CSV and the metrics as JSON.
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli_common.hpp"
#include "controllers/runtime.hpp"
#include "job_problem.hpp"
#include "jobs/job_spec.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

using nlohmann::json;

int run_simulate_closed_loop(const SimulateOptions& o, const json& given) {
  const jobs::JobSpec job = jobs::parse(given, o.job_path);
  const tuner::TuningProblem pb = problem_from_job(job, o.job_path);
  const plant::Model nominal(pb.plant);
  const auto controller =
      controllers::make_controller(pb.controller_type, nominal, pb.controller_settings);
  controllers::Params params = controller->default_params();
  params.values = pb.base_params.values;
  std::optional<std::uint64_t> draws_seed = o.seed;
  if (!o.gains_path.empty()) {
    // The one gain-file parser (controllers/gain_file.hpp); the job's controller runs with the
    // file's parameters (matched by name) and RBF initial weights.
    const json g = read_json_file(o.gains_path);
    try {
      const controllers::GainFile file = controllers::parse_gain_file(g);
      if (file.controller_type != pb.controller_type)
        throw std::invalid_argument("/controller_type: the gains are for \"" +
                                    file.controller_type + "\", the job's controller is \"" +
                                    pb.controller_type + "\"");
      controllers::check_gain_file_plant(file, nominal,
                                         o.allow_other_plant
                                             ? controllers::PlantCheck::kAllowOther
                                             : controllers::PlantCheck::kRequireSame);
      params = controllers::params_from_gain_file(file, *controller);
      const json& seed = file.provenance.contains("seed") ? file.provenance["seed"] : json();
      if (!draws_seed && seed.is_number_unsigned()) draws_seed = seed.get<std::uint64_t>();
    } catch (const std::invalid_argument& e) {
      throw pointer_error(o.gains_path, e);
    }
  }
  const tuner::Scenario* sc = &pb.scenarios.front();
  size_t sc_index = 0;  // in its list (tuning or held-out), as the final scoring indexes it
  if (!o.scenario.empty()) {
    sc = nullptr;
    for (const auto* list : {&pb.scenarios, &pb.validation})
      for (size_t i = 0; i < list->size(); ++i)
        if ((*list)[i].name == o.scenario) {
          sc = &(*list)[i];
          sc_index = i;
        }
    if (!sc) {
      std::string names;
      for (const auto* list : {&pb.scenarios, &pb.validation})
        for (const auto& s : *list) names += (names.empty() ? "" : ", ") + s.name;
      throw InputError(o.job_path, {{"/scenarios", "no scenario named \"" + o.scenario +
                                                       "\"; the job has: " + names}});
    }
  }
  // The draws of the final scoring of seed S (tuner/campaign.hpp kFinalScoreBatch): the
  // metrics then equal that run's result.json.
  const tuner::Scenario drawn = draws_seed
                                    ? tuner::scenario_with_draws(*sc, pb.job_seed, *draws_seed,
                                                                 tuner::kFinalScoreBatch, sc_index)
                                    : *sc;
  tuner::Trace trace;
  const tuner::RolloutResult r =
      tuner::rollout(nominal, *controller, params, drawn, pb.reference, pb.simulation, &trace);
  if (!o.trace_path.empty()) {
    std::ostringstream csv;
    csv << std::setprecision(17) << "time_s";
    for (const auto& n : q_columns(nominal)) csv << ',' << n;
    for (const auto& n : v_columns(nominal)) csv << ',' << n;
    csv << ",x_ref_m,y_ref_m,heading_ref_rad";
    for (int v = 0; v < nominal.nv(); ++v) {
      const std::string& n = nominal.v_names()[static_cast<size_t>(v)];
      csv << ",error_" << n.substr(0, n.size() - 4)
          << (nominal.prismatic_channel(v) ? "_m" : "_rad");
    }
    for (const auto& n : tau_columns(nominal)) csv << ",cmd_" << n;
    for (const auto& n : tau_columns(nominal)) csv << ',' << n;
    csv << ",lateral_error_m,ee_error_m";
    // Traction ratio of each drive wheel (tuner::traction_ratios; above 1 it would slip).
    Eigen::MatrixXd traction;
    tuner::traction_ratios(trace, tuner::scenario_plant(nominal, drawn), traction);
    if (traction.rows() == 2) csv << ",traction_R,traction_L";
    csv << '\n';
    for (int k = 0; k < trace.samples; ++k) {
      csv << trace.t[static_cast<size_t>(k)];
      for (int i = 0; i < trace.nq; ++i) csv << ',' << trace.q(i, k);
      for (int i = 0; i < trace.nv; ++i) csv << ',' << trace.eta(i, k);
      for (int i = 0; i < 3; ++i) csv << ',' << trace.base_ref(i, k);
      for (int i = 0; i < trace.nv; ++i) csv << ',' << trace.error(i, k);
      for (int i = 0; i < trace.nv; ++i) csv << ',' << trace.tau_cmd(i, k);
      for (int i = 0; i < trace.nv; ++i) csv << ',' << trace.tau_applied(i, k);
      csv << ',' << (trace.lateral.empty() ? 0.0 : trace.lateral[static_cast<size_t>(k)]) << ','
          << (trace.ee_error.empty() ? 0.0 : trace.ee_error[static_cast<size_t>(k)]);
      if (traction.rows() == 2) csv << ',' << traction(0, k) << ',' << traction(1, k);
      csv << '\n';
    }
    write_file_atomically(o.trace_path, csv.str());
  }
  const json metrics = json::parse(tuner::to_json(r));
  if (o.json_output) {
    std::cout << json{{"controller", pb.controller_type},
                      {"scenario", sc->name},
                      {"draws",
                       draws_seed ? json{{"final_scoring_seed", *draws_seed}} : json("as_written")},
                      {"result", metrics}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << pb.controller_type << " on scenario " << sc->name
              << (draws_seed
                      ? " (draws of the final scoring of seed " + std::to_string(*draws_seed) + ")"
                      : std::string())
              << ": " << tuner::to_string(r.reason) << " at " << r.stop_time << " s"
              << (r.message.empty() ? "" : " (" + r.message + ")") << "\n";
    if (r.controller_fallbacks > 0)
      std::cout << "  warning: the controller fell back to its safe command in "
                << r.controller_fallbacks << " control steps (its numerics failed)\n";
    for (const auto& [k, v] : r.metrics.to_map())
      std::cout << "  " << std::left << std::setw(28) << k << v << "\n";
    if (!o.trace_path.empty()) std::cout << "trace written to " << o.trace_path << "\n";
  }
  return r.completed() ? 0 : 3;
}

}  // namespace tuner_cli
