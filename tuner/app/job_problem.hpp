// Composition root: a validated job (jobs::JobSpec) becomes the engine's TuningProblem.
#pragma once

#include "jobs/job_spec.hpp"
#include "tuner/evaluator.hpp"

namespace tuner_cli {

/// Maps every field of the job onto the engine. Throws jobs::JobError naming the pointer for
/// the few combinations the engine does not support yet.
tuner::TuningProblem problem_from_job(const jobs::JobSpec& job, const std::string& file);

/// Appends the engine scenarios of the job scenario at `place` in its list, with `draws` noise
/// draws (>= 1): `s` itself, then copies named NAME#2 ... NAME#draws, each of weight 1 /
/// draws, their streams keyed by (place, draw) (tuner::Scenario::stream_index, draw): the
/// first draw has the streams the scenario has without draws, and no other scenario's change.
void append_draws(const tuner::Scenario& s, int place, int draws,
                  std::vector<tuner::Scenario>* out);

/// Engine scenario of a job scenario (pointer: its place in the job, for error messages);
/// job_drives: the job's /actuation (Scenario::own_drives when the scenario's differ).
tuner::Scenario scenario_from_job(const jobs::ScenarioSpec& s, const plant::Actuation& job_drives,
                                  const std::string& pointer, std::vector<jobs::JobIssue>* issues);

}  // namespace tuner_cli
