// Composition root: a validated job (jobs::JobSpec) becomes the engine's TuningProblem.
#pragma once

#include "jobs/job_spec.hpp"
#include "tuner/evaluator.hpp"

namespace tuner_cli {

/// Maps every field of the job onto the engine. Throws jobs::JobError naming the pointer for
/// the few combinations the engine does not support yet.
tuner::TuningProblem problem_from_job(const jobs::JobSpec& job, const std::string& file);

/// Engine scenario of a job scenario (pointer: its place in the job, for error messages);
/// job_drives: the job's /actuation (Scenario::own_drives when the scenario's differ).
tuner::Scenario scenario_from_job(const jobs::ScenarioSpec& s, const plant::Actuation& job_drives,
                                  const std::string& pointer, std::vector<jobs::JobIssue>* issues);

}  // namespace tuner_cli
