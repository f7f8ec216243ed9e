#include "resources.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include "plant/model.hpp"

namespace tuner_cli {

namespace {

constexpr double kDouble = 8.0;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, v == std::floor(v) && std::abs(v) < 1e9 ? "%.0f" : "%.3g", v);
  return buf;
}

}  // namespace

std::string human_bytes(double b) {
  char buf[32];
  if (b < 1e3) {
    std::snprintf(buf, sizeof buf, "%.0f B", b);
  } else if (b < 1024.0 * 1024.0) {
    std::snprintf(buf, sizeof buf, "%.0f kB", b / 1e3);
  } else {
    const char* units[] = {"MiB", "GiB", "TiB", "PiB"};
    double v = b / (1024.0 * 1024.0);
    int u = 0;
    for (; u < 3 && v >= 1024.0; ++u) v /= 1024.0;
    std::snprintf(buf, sizeof buf, v < 10 ? "%.1f %s" : "%.0f %s", v, units[u]);
  }
  return buf;
}

double resident_bytes() {
  std::ifstream in("/proc/self/statm");
  double size = 0, resident = 0;
  if (!(in >> size >> resident)) return 0.0;
  return resident * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

double peak_resident_bytes() {
  std::ifstream in("/proc/self/status");
  std::string key;
  double kb = 0;
  while (in >> key) {
    if (key == "VmHWM:") {
      in >> kb;
      return kb * 1024.0;
    }
    in.ignore(1 << 12, '\n');
  }
  return 0.0;
}

ResourceEstimate estimate_resources(const jobs::JobSpec& job, const tuner::TuningProblem& pb,
                                    int threads) {
  ResourceEstimate e;
  const plant::Model model(pb.plant);
  const double nq = model.nq(), nv = model.nv();
  const tuner::SimulationSettings& sim = pb.simulation;
  const double samples = std::floor(sim.duration / sim.control_period + 1e-9) + 1.0;
  const double steps_per_rollout = std::round(sim.duration / sim.dt);
  const double ns = static_cast<double>(pb.scenarios.size());
  const double nval = static_cast<double>(pb.validation.size());
  const double runs = static_cast<double>(job.optimizers.size() * job.seeds.size());
  const double budget = static_cast<double>(job.budget.evaluations);
  const double nthreads = threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());

  // The field that makes the rollouts long: the duration, or a control period / step below the
  // defaults' 1 ms.
  const std::string length_pointer =
      sim.control_period < 1e-4 ? "/simulation/control_period" : "/simulation/duration";

  // One rollout: its metric trace (tuner::Trace without the full rows) and controller state.
  const double trace_rows = nq + 4 * nv + 10, full_rows = trace_rows + 4 * nv;
  const double trace = kDouble * samples * trace_rows;
  const controllers::ControllerSettings& cs = pb.controller_settings;
  const double hidden = cs.rbf.enabled ? cs.rbf.hidden : 0.0;
  const double inputs = cs.rbf.input == controllers::RbfInput::kErrorAndRate ? 2.0 : 1.0;
  const double memory = cs.fractional.method == controllers::FractionalSettings::GrunwaldLetnikov
                            ? cs.fractional.memory_length
                            : 64.0;
  const double rbf_state = kDouble * nv * (inputs + 4) * hidden;
  const double state = kDouble * nv * 4 * memory + rbf_state + 256e3;

  // Rollouts in flight: with pruning every scenario of two candidates per thread.
  const double live = nthreads * 2 * ns;
  e.items.push_back({ns > 50 ? "/scenarios" : length_pointer,
                     number(live) + " rollouts in flight (" + number(nthreads) +
                         " threads x 2 candidates x " + number(ns) + " scenarios) x " +
                         human_bytes(trace + state - rbf_state) + " of trace and state",
                     live * (trace + state - rbf_state)});
  if (rbf_state > 0)
    e.items.push_back({"/controller/settings/rbf/hidden",
                       "RBF networks of " + number(live) + " rollouts in flight (" +
                           number(hidden) + " nodes x " + number(nv) + " channels)",
                       live * rbf_state});

  // The largest batch: candidates with their networks and optimizer state.
  double batch = 0;
  size_t batch_of = 0;
  for (size_t i = 0; i < job.optimizers.size(); ++i) {
    const double p = std::max(1, job.optimizers[i].population);
    if (p > batch) {
      batch = p;
      batch_of = i;
    }
  }
  const double candidate = kDouble * 64 * 8 + 512;
  const double candidate_rbf = kDouble * nv * (inputs + 2) * hidden;
  e.items.push_back({"/optimizers/" + std::to_string(batch_of) + "/population",
                     number(batch) + " candidates of /optimizers/" + std::to_string(batch_of) +
                         " x " + human_bytes(candidate),
                     batch * candidate});
  if (candidate_rbf > 0)
    e.items.push_back({"/controller/settings/rbf/hidden",
                       "RBF networks of " + number(batch) + " candidates (" + number(hidden) +
                           " nodes x " + number(nv) + " channels)",
                       batch * candidate_rbf});

  // Final scoring: full traces of every scenario (report and trace outputs), the RBF fit.
  if (job.outputs.report || job.outputs.trace)
    e.items.push_back({"/outputs/report",
                       number(ns + nval) + " full traces of the final scoring x " +
                           human_bytes(kDouble * samples * full_rows),
                       (ns + nval) * kDouble * samples * full_rows * (job.outputs.trace ? 4 : 1)});
  if (job.rbf_fit.mode != jobs::RbfFitSpec::Mode::kNone && hidden > 0)
    e.items.push_back(
        {"/controller/settings/rbf/hidden",
         "RBF fit samples (" + number(ns * samples) + " x " + number(hidden) + " nodes)",
         ns * kDouble * samples * (full_rows + nv * (inputs * hidden + 2)) +
             2 * kDouble * ns * samples * hidden});

  // History of every run and the record.
  e.items.push_back(
      {"/budget/evaluations",
       "optimizer history of " + number(runs) + " runs x " + number(budget) + " evaluations",
       runs * 48.0 * std::min(budget, 1e7)});
  e.items.push_back({"/seeds", "record and checkpoint of " + number(runs) + " runs",
                     runs * (ns + nval + 2) * 4e3 * 3});
  e.items.push_back({"", "the program, the plant, the reference", 64e6 + samples * 48 * 3});

  std::sort(e.items.begin(), e.items.end(),
            [](const ResourceItem& a, const ResourceItem& b) { return a.bytes > b.bytes; });
  for (const auto& i : e.items) e.peak_bytes += i.bytes;

  e.plant_steps = runs * (budget * ns + ns + nval) * steps_per_rollout;
  e.steps_pointer = steps_per_rollout > 1e6 ? (sim.dt < 1e-4 ? "/simulation/dt" : length_pointer)
                    : ns > 50               ? "/scenarios"
                                            : "/budget/evaluations";
  return e;
}

std::vector<jobs::JobIssue> resource_issues(const ResourceEstimate& e,
                                            const jobs::LimitsSpec& limits) {
  std::vector<jobs::JobIssue> out;
  const double cap = static_cast<double>(limits.memory_mib) * 1024.0 * 1024.0;
  if (e.peak_bytes > cap) {
    const ResourceItem& top = e.items.front();
    out.push_back(
        {top.pointer.empty() ? "/limits/memory_mib" : top.pointer,
         "the job needs an estimated " + human_bytes(e.peak_bytes) +
             " of memory, above /limits/memory_mib = " + std::to_string(limits.memory_mib) +
             " MiB; most of it: " + top.what + " = " + human_bytes(top.bytes) +
             " (reduce this field, or raise the limit if the machine has the memory)"});
  }
  if (e.plant_steps > limits.plant_steps)
    out.push_back({e.steps_pointer,
                   "the job needs up to " + number(e.plant_steps) +
                       " plant steps, above /limits/plant_steps = " + number(limits.plant_steps) +
                       " (reduce this field, or raise the limit)"});
  return out;
}

}  // namespace tuner_cli
