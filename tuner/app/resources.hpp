// What a job will cost before it runs (docs/jobs.md "limits"): its peak memory and its plant
// integration steps, estimated from the job's sizes, and the refusal of a job whose estimate
// exceeds its caps, naming the field that drives the estimate.
//
// The estimate is an upper bound of the tuner's own allocations for the sizes that grow with a
// job (measured against peak RSS in tests/cli/memory_limits.sh): the candidates of the largest
// batch with their RBF networks and optimizer state; the rollouts in flight (with pruning, every
// scenario of two candidates per thread at once, each with its metric trace and controller
// state); the full traces of the final scoring behind the report; the RBF fit's samples; the
// optimizer history and the record. Plant steps: optimizers x seeds x (budget x tuning
// scenarios + tuning and held-out scenarios of the final scoring) x duration / dt, before
// pruning.
//
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "jobs/job_spec.hpp"
#include "jobs/validate.hpp"
#include "tuner/evaluator.hpp"

namespace tuner_cli {

struct ResourceItem {
  std::string pointer;  ///< the job field that drives it, e.g. "/optimizers/0/population"
  std::string what;     ///< e.g. "30 candidates of /optimizers/0 x 1.2 kB"
  double bytes = 0.0;
};

struct ResourceEstimate {
  double peak_bytes = 0.0;
  double plant_steps = 0.0;
  std::string steps_pointer;        ///< the field that drives plant_steps most
  std::vector<ResourceItem> items;  ///< largest first
};

/// The estimate for `job` (mapped to `problem`) run with `threads` evaluator threads (0 = all
/// cores).
ResourceEstimate estimate_resources(const jobs::JobSpec& job, const tuner::TuningProblem& problem,
                                    int threads);

/// Issues for the caps `estimate` exceeds (empty when within them): the driving field's pointer
/// and "estimated ... exceeds /limits/...".
std::vector<jobs::JobIssue> resource_issues(const ResourceEstimate& estimate,
                                            const jobs::LimitsSpec& limits);

/// "1.5 GiB", "730 MiB", "12 kB".
std::string human_bytes(double bytes);

/// Resident memory of this process now, bytes (/proc/self/statm; 0 when unavailable).
double resident_bytes();

/// Peak resident memory of this process so far, bytes (VmHWM of /proc/self/status; 0 when
/// unavailable).
double peak_resident_bytes();

}  // namespace tuner_cli
