// `tuner experiment`: see experiment.hpp. The tuning is tuner::run_tuning on the variant's job
// (the same machinery as `tuner run`); scoring replays the final gains on every scenario of
// the base job with the final-scoring draws of the run (tuner::kFinalScoreBatch), recording
// the trace for the experiment metrics (docs/paper.md "Metrics") and the plots.
#include "experiment.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "results/files.hpp"
#include "tuner/campaign.hpp"
#include "tuner/metrics.hpp"
#include "tuner/pagmo_optimizer.hpp"
#include "tuner/paper_metrics.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
/// Relative change of the reference speed that ends the speed step (round-off of a constant).
constexpr double kSameSpeed = 1e-12;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The experiment metrics of one recorded rollout (names: jobs::experiment_metrics()).
std::map<std::string, double> rollout_metrics(const jobs::ExperimentSpec& spec,
                                              const tuner::Trace& tr, const tuner::RolloutResult& r,
                                              const plant::Model& model, ExperimentSeries* series) {
  std::map<std::string, double> m;
  for (const auto& info : jobs::experiment_metrics()) m[std::string(info.name)] = kNaN;
  const int n = tr.samples;
  if (!r.completed() || n < 2) return m;  // a rollout that stopped early has no such figures
  const auto t = tr.time();
  const size_t un = static_cast<size_t>(n);
  std::vector<double> err;
  if (spec.feedback_error == "along_track")
    err.assign(tr.along_track.begin(), tr.along_track.begin() + n);
  else if (spec.feedback_error == "lateral")
    err.assign(tr.lateral.begin(), tr.lateral.begin() + n);
  else {
    const auto row = tr.row(tr.error, model.arm_v_offset());
    err.assign(row.begin(), row.end());
  }
  const bool mobile = model.arm_q_offset() > 0;
  std::vector<double> x(un, 0.0), x_ref(un, 0.0), vx(un, 0.0), vx_ref(un, 0.0);
  if (mobile)
    for (size_t k = 0; k < un; ++k) {
      const int kk = static_cast<int>(k);
      x[k] = tr.q(0, kk);
      x_ref[k] = tr.base_ref(0, kk);
      vx[k] = tr.base_speed[k] * std::cos(tr.q(2, kk));
      vx_ref[k] = tr.base_speed_ref[k] * std::cos(tr.base_ref(2, kk));
    }
  // The band is the stable state's only when the error has settled a whole window before it.
  const tuner::SettledBand band =
      tuner::settled_band(t, err, spec.settle_fraction, spec.steady_window);
  if (band.settled) {
    m["error_settling_time"] = band.settling_time;
    m["error_band"] = band.band;
  }
  if (mobile) {
    const tuner::SettledBand position =
        tuner::settled_band(t, std::span<const double>(tr.base_error.data(), un),
                            spec.settle_fraction, spec.steady_window);
    if (position.settled) m["position_settling_time"] = position.settling_time;
    m["final_x_speed"] = tuner::final_window_mean(t, vx, spec.steady_window);
    m["mean_x_speed"] = tuner::mean_rate(t, x);
  }
  m["speed_settling_time"] = r.metrics.settling_time;
  m["rise_time"] = r.metrics.rise_time;
  m["overshoot_percent"] = r.metrics.overshoot_percent;
  if (mobile) {
    // The speed step from rest to the reference speed at t = 0, over the samples before the
    // reference speed first changes: the rollout's own step metrics take the final reference
    // speed as the target, which is 0 when a straight line of given length ends with the run
    // (the 15 m run of section 4.2).
    const double v0 = tr.base_speed_ref[0];
    size_t end = 1;
    while (end < un &&
           std::abs(tr.base_speed_ref[end] - v0) <= kSameSpeed * std::max(1.0, std::abs(v0)))
      ++end;
    if (end >= 2) {
      tuner::StepResponseOptions so;
      so.y_initial = 0.0;
      so.y_final = v0;
      const tuner::StepResponse sr =
          tuner::step_response(t.subspan(0, end), {tr.base_speed.data(), end}, so);
      m["rise_time"] = sr.rise_defined ? sr.rise_time : kNaN;
      m["overshoot_percent"] = sr.step_defined ? sr.overshoot_percent : kNaN;
      m["speed_settling_time"] = sr.settled ? sr.settling_time : kNaN;
    }
  }
  m["lateral_rmse"] = r.metrics.lateral_rmse;
  m["along_track_rmse"] = r.metrics.along_track_rmse;
  if (series) {
    series->t.assign(t.begin(), t.end());
    series->feedback_error = err;
    series->x = x;
    series->x_ref = x_ref;
    series->x_speed = vx;
    series->x_speed_ref = vx_ref;
  }
  return m;
}

// Budget-scaled job of a variant: budget x scale, at least kMinScaledBudget (the same for every
// variant); a PSO / SSA / pagmo population (random-search batch) larger than half the scaled
// budget is reduced to it, so that at least two iterations run. The floor is twice the largest
// smallest population of any optimizer (pagmo's SADE: 7).
constexpr std::int64_t kMinScaledBudget = 14;
json scaled_job(const jobs::ExperimentSpec& spec, std::size_t i, double scale,
                std::int64_t* full_budget, const std::string& file) {
  json job = spec.variant_job(i);
  const jobs::JobSpec parsed = jobs::parse(job, file);  // file: the base of relative URDF paths
  *full_budget = parsed.budget.evaluations;
  std::int64_t budget = std::max<std::int64_t>(
      kMinScaledBudget, std::llround(static_cast<double>(*full_budget) * scale));
  if (scale == 1.0) budget = *full_budget;
  job["budget"]["evaluations"] = budget;
  if (spec.variants[i].tuned()) {
    json& o = job["optimizers"][0];
    const std::string type = o.value("type", std::string());
    if (type == "pso" || type == "ssa") {
      const std::int64_t pop = o.value("population", std::int64_t{100});
      const std::int64_t min_pop = type == "ssa" ? 3 : 2;
      if (pop > budget / 2) o["population"] = std::max<std::int64_t>(min_pop, budget / 2);
    } else if (type == "random") {
      const std::int64_t batch = o.value("batch", std::int64_t{100});
      if (batch > budget / 2) o["batch"] = std::max<std::int64_t>(1, budget / 2);
    } else if (type == "cmaes" || type == "xnes" || type == "sade" || type == "pagmo_pso") {
      using tuner::PagmoAlgorithm;
      const PagmoAlgorithm a = type == "cmaes"  ? PagmoAlgorithm::kCmaes
                               : type == "xnes" ? PagmoAlgorithm::kXnes
                               : type == "sade" ? PagmoAlgorithm::kSade
                                                : PagmoAlgorithm::kPsoGen;
      const std::int64_t pop =
          o.value("population", std::int64_t{tuner::PagmoOptions::default_population(a)});
      if (pop > budget / 2)
        o["population"] =
            std::max<std::int64_t>(tuner::PagmoOptions::min_population(a), budget / 2);
    }
  }
  return job;
}

}  // namespace

int run_experiment(const ExperimentOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const json doc = read_json_file(opt.file);
  const jobs::ExperimentSpec spec = jobs::parse_experiment(doc, opt.file);
  if (!(std::isfinite(opt.budget_scale) && opt.budget_scale > 0.0 && opt.budget_scale <= 1.0))
    throw InputError(opt.file, {{"--budget-scale",
                                 "must be in (0, 1], got " + std::to_string(opt.budget_scale)}});
  ExperimentRun run;
  run.spec = &spec;
  run.file = opt.file;
  run.command = opt.command;
  run.started_utc = results::utc_now_iso8601();
  run.budget_scale = opt.budget_scale;
  if (opt.seeds) {
    if (*opt.seeds < 1) throw InputError(opt.file, {{"--seeds", "must be >= 1"}});
    for (int k = 0; k < *opt.seeds; ++k)
      run.seeds.push_back(static_cast<size_t>(k) < spec.seeds.size()
                              ? spec.seeds[static_cast<size_t>(k)]
                              : static_cast<std::uint64_t>(k + 1));
  } else {
    run.seeds = spec.seeds;
  }
  // Report folder: checked before any work; written at the end through a temporary sibling.
  const fs::path folder = opt.out_dir.empty()
                              ? fs::path("runs") / "paper" / spec.name / results::default_run_id()
                              : fs::path(opt.out_dir);
  if (fs::exists(folder))
    throw InputError(opt.file, {{"--out", "the report folder " + folder.string() +
                                              " already exists; give a new one"}});
  const std::string fe = spec.feedback_error;
  run.feedback_error_unit = fe == "joint1" ? "rad" : "m";

  const int variants = static_cast<int>(spec.variants.size());
  std::cerr << "tuner: experiment " << spec.name << ": " << variants << " variants x "
            << run.seeds.size() << " seed(s), budget scale " << opt.budget_scale << "\n";
  for (int vi = 0; vi < variants; ++vi) {
    const jobs::ExperimentVariant& v = spec.variants[static_cast<size_t>(vi)];
    ExperimentVariantOutcome out;
    out.name = v.name;
    out.tuned = v.tuned();
    std::int64_t full_budget = 0;
    const json job =
        scaled_job(spec, static_cast<size_t>(vi), opt.budget_scale, &full_budget, opt.file);
    run.full_budget = std::max(run.full_budget, full_budget);
    JobOverrides ov;
    ov.threads = opt.threads;
    const PreparedJob pj = prepare_job(job, opt.file, ov);
    const tuner::TuningProblem& pb = pj.problem;
    tuner::Evaluator ev(pb, pj.job.threads);
    const plant::Model nominal(pb.plant);
    if (out.tuned) {
      out.optimizer = job["optimizers"][0];
      out.budget = pj.job.budget.evaluations;
    }
    for (size_t si = 0; si < run.seeds.size(); ++si) {
      const std::uint64_t seed = run.seeds[si];
      const auto ts = std::chrono::steady_clock::now();
      ExperimentSeedOutcome so;
      so.seed = seed;
      so.tuning_cost = kNaN;
      controllers::Params params;
      std::cerr << "tuner: [" << vi + 1 << "/" << variants << "] " << v.name << " seed " << seed
                << (out.tuned ? ": tuning with " + pj.job.optimizers[0].name + ", " +
                                    std::to_string(out.budget) + " evaluations"
                              : ": not tuned (its values)")
                << "\n";
      if (out.tuned) {
        const jobs::OptimizerSpec& os = pj.job.optimizers[0];
        tuner::OptimizerSpec ospec;
        ospec.type = os.type;
        ospec.label = os.name;
        ospec.options = os.options;
        tuner::RunControl ctl;
        auto last = std::chrono::steady_clock::now();
        ctl.on_progress = [&](const tuner::Progress& p) {
          const auto now = std::chrono::steady_clock::now();
          if (now - last < std::chrono::seconds(2) && p.evaluations < p.budget) return;
          last = now;
          std::cerr << "tuner:   it " << p.iteration << "  eval " << p.evaluations << "/"
                    << p.budget << "  best " << std::setprecision(6) << p.best_cost << "  "
                    << std::setprecision(4) << p.evaluations_per_s << " eval/s\n";
        };
        const tuner::RunResult r =
            tuner::run_tuning(ev, ospec, seed, seed, pj.job.budget.evaluations, ctl);
        params = r.best_params;
        so.tuning_cost = r.tuning_cost;
        so.evaluations = r.summary.evaluations;
        so.untuned_cost = r.diagnostics ? r.diagnostics->default_tuning_cost : kNaN;
        if (r.diagnostics) so.diagnostics = r.diagnostics->to_json();
        if (r.rbf_fit_decision) so.rbf_fit = tuner::rbf_fit_decision_json(*r.rbf_fit_decision);
      } else {
        params = ev.params_for(ev.initial_point());
        if (pb.rbf_fit == tuner::RbfFitMode::kFinal) {  // as run_tuning does for tuned gains
          const tuner::Evaluator::RbfFitDecision d =
              ev.fit_rbf_if_not_worse(params, seed, tuner::kFinalScoreBatch, nullptr);
          params = d.params;
          so.rbf_fit = tuner::rbf_fit_decision_json(d);
          so.untuned_cost = d.cost();  // scored with these draws by the decision
        } else {
          if (pb.rbf_fit == tuner::RbfFitMode::kEveryEvaluation)
            params = ev.fit_rbf(params, nullptr);
          (void)ev.score(params, pb.scenarios, seed, tuner::kFinalScoreBatch, &so.untuned_cost);
        }
      }
      so.gains = json::object();
      const auto& infos = ev.controller().parameters();
      for (size_t k = 0; k < infos.size() && k < params.values.size(); ++k)
        so.gains[infos[k].name] = params.values[k];
      // Score on every scenario under the final-scoring draws of this run.
      for (const auto* list : {&pb.scenarios, &pb.validation})
        for (size_t s = 0; s < list->size(); ++s) {
          const tuner::Scenario d =
              tuner::scenario_with_draws((*list)[s], pb.job_seed, seed, tuner::kFinalScoreBatch, s);
          tuner::Trace trace;
          const tuner::RolloutResult r = tuner::rollout(nominal, ev.controller(), params, d,
                                                        pb.reference, pb.simulation, &trace);
          ExperimentSeries* series = si == 0 ? &out.series[d.name] : nullptr;
          so.metrics[d.name] = rollout_metrics(spec, trace, r, nominal, series);
          so.stop_reason[d.name] =
              r.completed() ? "completed"
                            : tuner::to_string(r.reason) + " at " + std::to_string(r.stop_time) +
                                  " s" + (r.message.empty() ? "" : " (" + r.message + ")");
        }
      so.wall_time_s = seconds_since(ts);
      std::cerr << "tuner:   done in " << std::fixed << std::setprecision(1) << so.wall_time_s
                << " s" << std::defaultfloat << "\n";
      out.seeds.push_back(std::move(so));
    }
    run.variants.push_back(std::move(out));
  }
  run.wall_time_s = seconds_since(t0);

  // Write everything into a temporary sibling folder, then rename it into place.
  const fs::path parent = folder.has_parent_path() ? folder.parent_path() : fs::path(".");
  fs::create_directories(parent);
  const fs::path tmp =
      parent / ("." + folder.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  json results;
  try {
    results = write_experiment_report(run, tmp.string());
    fs::rename(tmp, folder);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  std::cerr << "tuner: report folder " << folder.string() << " (" << std::fixed
            << std::setprecision(1) << run.wall_time_s << " s)\n"
            << std::defaultfloat;
  if (opt.json_output) {
    std::cout << json{{"report_folder", folder.string()},
                      {"wall_time_s", run.wall_time_s},
                      {"orderings", results["orderings"]}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << "report folder: " << folder.string() << "\n";
    for (const auto& o : results["orderings"])
      std::cout << "  " << o["scenario"].get<std::string>() << " / "
                << o["metric"].get<std::string>() << ": " << o["ours_text"].get<std::string>()
                << "  [" << o["verdict"].get<std::string>() << "]\n";
  }
  return 0;
}

}  // namespace tuner_cli
