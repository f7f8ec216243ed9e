// The `tuner` command: composition root of plant, controllers, engine, jobs and results.
// Logs and progress go to stderr; machine output (--json) to stdout.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <new>
#include <optional>

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "experiment.hpp"
#include "jobs/validate.hpp"
#include "run.hpp"
#include "serve.hpp"

namespace {
template <typename Issues>
int print_issues(const std::string& file, const Issues& issues) {
  for (const auto& i : issues)
    std::cerr << file << ": " << (i.pointer.empty() ? "(document)" : i.pointer) << ": " << i.message
              << "\n";
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tuner: offline gain tuning for mobile-manipulator trajectory controllers"};
#if TUNER_WITH_MPI
  app.set_version_flag("--version", std::string("tuner ") + TUNER_VERSION + " (with MPI)");
#else
  app.set_version_flag("--version", std::string("tuner ") + TUNER_VERSION);
#endif
  app.require_subcommand(1);

  tuner_cli::SimulateOptions so;
  CLI::App* sim = app.add_subcommand(
      "simulate",
      "Run one rollout of a job: closed loop, or open loop for controller none/constant");
  sim->add_option("job", so.job_path, "Job file (JSON)")->required();
  sim->add_option("--gains", so.gains_path,
                  "Gain file (gains.json of a run) replacing the job's values");
  sim->add_option("--scenario", so.scenario,
                  "Scenario name, tuning or held-out (default: the first)");
  sim->add_option("--trace", so.trace_path, "Write the trajectory as CSV with a header");
  sim->add_option("--seed", so.seed,
                  "Scenario draws of the final scoring of the runs with this seed (default: the "
                  "gain file's seed, else the scenario as written)");
  sim->add_flag("--json", so.json_output, "Print the summary / metrics as JSON on stdout");
  sim->add_flag("--allow-other-plant", so.allow_other_plant,
                "Run --gains tuned on another nominal plant than the job's (refused otherwise)");

  tuner_cli::RunOptions run;
  CLI::App* run_cmd = app.add_subcommand(
      "run", "Tune: run every optimizer and seed of a job and write a run folder");
  run_cmd->add_option("job", run.job_path,
                      "Job file (JSON); may be left out with --resume (the folder's job.json)");
  run_cmd->add_option("--threads", run.threads, "Worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  run_cmd->add_option("--seed", run.seed, "Run this seed only (replaces the job's seeds)");
  run_cmd->add_option("--budget", run.budget, "Evaluations per optimizer run (replaces the job's)")
      ->check(CLI::PositiveNumber);
  run_cmd->add_option("--out", run.out_dir, "Runs folder (default: the job's outputs.dir, runs)");
  run_cmd->add_option("--resume", run.resume_dir,
                      "Resume the interrupted run in this run folder (with the overrides it "
                      "started with)");
  run_cmd->add_flag("--json", run.json_output, "Print the summary as JSON on stdout");

  tuner_cli::ExperimentOptions ex;
  CLI::App* ex_cmd = app.add_subcommand(
      "experiment",
      "Reproduce one experiment of the seed paper (jobs/paper/*.json): tune, score, report");
  ex_cmd->add_option("file", ex.file, "Experiment file (JSON, docs/paper.md)")->required();
  ex_cmd->add_option("--seeds", ex.seeds, "Run the first N seeds (default: the file's)")
      ->check(CLI::PositiveNumber);
  ex_cmd
      ->add_option("--budget-scale", ex.budget_scale,
                   "Multiply every tuned variant's budget (reduced runs), in (0, 1]")
      ->check(CLI::Range(1e-9, 1.0));
  ex_cmd->add_option("--threads", ex.threads, "Worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  ex_cmd->add_option("--out", ex.out_dir,
                     "Report folder, must not exist (default: runs/paper/<experiment>/<id>)");
  ex_cmd->add_flag("--json", ex.json_output, "Print the folder and orderings as JSON on stdout");

  std::vector<std::string> compare_runs;
  std::string compare_html;
  bool compare_json = false;
  double compare_target = NAN;
  bool compare_mixed = false;
  CLI::App* cmp = app.add_subcommand(
      "compare", "Compare optimizer runs across seeds (tables, Mann-Whitney U, anytime curves)");
  cmp->add_option("runs", compare_runs, "Run folders or result.json files")->required();
  cmp->add_option("--target", compare_target,
                  "Target cost for evaluations / time to reach (default: median final cost)");
  cmp->add_flag("--json", compare_json, "Print JSON on stdout");
  cmp->add_flag("--allow-mixed", compare_mixed,
                "Compare runs of different jobs or budgets, grouped per job");
  cmp->add_option("--html", compare_html, "Also write an HTML comparison to this file");

  std::string export_run, export_format = "json", export_optimizer;
  std::optional<std::uint64_t> export_seed;
  CLI::App* exp =
      app.add_subcommand("export", "Write the gain file of a run (best run by default) to stdout");
  exp->add_option("run", export_run, "Run folder or result.json")->required();
  exp->add_option("--format", export_format, "json | ros2 | header | csv")->default_val("json");
  exp->add_option("--optimizer", export_optimizer, "Optimizer label of the run to export");
  exp->add_option("--seed", export_seed, "Seed of the run to export");
  std::string export_node;
  exp->add_option("--node-name", export_node,
                  "ros2: the node name (a ROS name or /**); default: the job name with every "
                  "character outside [A-Za-z0-9_] replaced by _, as in the run's gains.yaml");
  results::HeaderOptions export_header;
  exp->add_option("--prefix", export_header.prefix,
                  "header: the name of the symbols and the include guard (a C identifier); "
                  "default: the controller type");
  exp->add_flag("--float", export_header.float_constants,
                "header: float constants (each value rounded to the nearest float)");

  tuner_cli::EvaluateOptions eo;
  CLI::App* eval_cmd = app.add_subcommand(
      "evaluate",
      "Score candidate gains from stdin (JSON lines) with the job's objective: for outside "
      "optimizers");
  eval_cmd->add_option("job", eo.job_path, "Job file (JSON)")->required();
  eval_cmd->add_option("--seed", eo.seed,
                       "Scenario draws of the final scoring of this seed (default: the job's "
                       "first)");
  eval_cmd->add_option("--threads", eo.threads, "Worker threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  eval_cmd->add_flag("--held-out", eo.held_out, "Also score the held-out scenarios");
  eval_cmd
      ->add_option("--batch", eo.batch,
                   "At most this many candidates that arrived together are scored together, "
                   "in parallel")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();

  tuner_cli::VerifyOptions vo;
  std::string verify_precision = "double";
  CLI::App* ver = app.add_subcommand(
      "verify",
      "Re-simulate a run's gain file as the target runs it (float32, delay, jitter) and report "
      "each metric's change");
  ver->add_option("run", vo.run, "Run folder or result.json")->required();
  ver->add_option("--gains", vo.gains_path, "Gain file to check (default: RUN/gains.json)");
  ver->add_option("--precision", verify_precision,
                  "double | float32: the constants as the target holds them")
      ->check(CLI::IsMember({"double", "float32"}))
      ->default_val("double");
  ver->add_option("--delay", vo.delay, "Extra control periods of actuation delay, every channel")
      ->check(CLI::NonNegativeNumber);
  ver->add_option("--jitter", vo.jitter,
                  "Control-period jitter, s: each sample late by up to this much (uniform)")
      ->check(CLI::NonNegativeNumber);
  ver->add_option("--tolerance", vo.tolerance,
                  "Relative change of a metric that is flagged (default 0.05)")
      ->check(CLI::PositiveNumber);
  ver->add_flag("--json", vo.json_output, "Print every metric's change as JSON on stdout");

  std::vector<std::string> validate_files;
  CLI::App* val =
      app.add_subcommand("validate", "Check job files: one line per problem, exit 2 if any");
  val->add_option("jobs", validate_files, "Job files (JSON)")->required();
  CLI::App* schema = app.add_subcommand("schema", "Print the job JSON Schema");

  tuner_cli::ServeOptions serve;
  CLI::App* serve_cmd = app.add_subcommand(
      "serve", "HTTP job service: submit, watch, cancel jobs and fetch gains (docs/service.md)");
  serve_cmd->add_option("--db", serve.db_path, "SQLite job database (created when missing)")
      ->required();
  serve_cmd->add_option("--data", serve.data_dir,
                        "Folder of the run folders (default: <db name>-runs beside the db)");
  serve_cmd->add_option("--host", serve.host, "Address to bind")->default_val("127.0.0.1");
  serve_cmd->add_option("--port", serve.port, "TCP port (0 = any free port)")
      ->default_val(8080)
      ->check(CLI::Range(0, 65535));
  serve_cmd->add_option("--workers", serve.workers, "Jobs run at once (0 = only queue them)")
      ->default_val(1)
      ->check(CLI::Range(0, 256));
  serve_cmd->add_option("--token", serve.token,
                        "Bearer token required on every request (default: $TUNER_TOKEN)");
  serve_cmd
      ->add_option("--job-threads", serve.job_threads,
                   "Evaluator threads per job (0 = the job's threads field)")
      ->check(CLI::NonNegativeNumber);
  serve_cmd->add_option("--max-body", serve.max_body_bytes, "Largest request body, bytes")
      ->check(CLI::PositiveNumber);
  serve_cmd
      ->add_option("--timeout", serve.request_timeout_s,
                   "Deadline of a request's body and handler, and of each write, s")
      ->check(CLI::PositiveNumber);
  serve_cmd
      ->add_option("--header-timeout", serve.header_timeout_s,
                   "Deadline of a request's line and headers, s (slow clients are cut off)")
      ->check(CLI::PositiveNumber);
  serve_cmd
      ->add_option("--max-connections", serve.max_connections,
                   "Connections served at once; more are answered 503")
      ->check(CLI::Range(1, 4096));
  serve_cmd
      ->add_option("--max-attempts", serve.max_attempts,
                   "Starts of one job (each ended by a stop or a crash) before it is FAILED")
      ->check(CLI::Range(1, 1000000));
  serve_cmd
      ->add_option("--max-job-memory", serve.max_job_memory_mib,
                   "Largest /limits/memory_mib a job may ask for, MiB")
      ->check(CLI::Range(64, 1048576));
  serve_cmd
      ->add_option("--max-job-steps", serve.max_job_plant_steps,
                   "Largest /limits/plant_steps a job may ask for")
      ->check(CLI::PositiveNumber);
  serve_cmd->add_option("--lease", serve.lease_s, "Worker lease, s (renewed every second)")
      ->check(CLI::Range(2.0, 86400.0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (sim->parsed()) return tuner_cli::run_simulate(so);
    if (run_cmd->parsed()) {
      for (int i = 0; i < argc; ++i) run.command += (i ? " " : "") + std::string(argv[i]);
      return tuner_cli::run_job(run);
    }
    if (ex_cmd->parsed()) {
      for (int i = 0; i < argc; ++i) ex.command += (i ? " " : "") + std::string(argv[i]);
      return tuner_cli::run_experiment(ex);
    }
    if (serve_cmd->parsed()) {
      if (serve.token.empty())
        if (const char* t = std::getenv("TUNER_TOKEN")) serve.token = t;
      return tuner_cli::run_serve(serve);
    }
    if (cmp->parsed())
      return tuner_cli::run_compare(compare_runs, compare_target, compare_json, compare_html,
                                    compare_mixed);
    if (exp->parsed())
      return tuner_cli::run_export(export_run, export_format, export_optimizer, export_seed,
                                   export_node, export_header);
    if (eval_cmd->parsed()) return tuner_cli::run_evaluate(eo);
    if (ver->parsed()) {
      vo.float32 = verify_precision == "float32";
      return tuner_cli::run_verify(vo);
    }
    if (val->parsed()) return tuner_cli::validate_job_files(validate_files, std::cerr);
    if (schema->parsed()) {
      std::cout << jobs::schema_text();
      return 0;
    }
  } catch (const jobs::JobError& e) {
    return print_issues(e.file(), e.issues());
  } catch (const tuner_cli::InputError& e) {
    return print_issues(e.file(), e.issues());
  } catch (const std::bad_alloc&) {
    std::cerr << "tuner: error: out of memory (the job's /limits/memory_mib caps what `tuner "
                 "validate` accepts; this machine had less free)\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "tuner: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
