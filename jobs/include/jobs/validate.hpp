// Validation of job files (format version 1, jobs/schema/job.schema.json, docs/jobs.md).
//
// validate() reports EVERY problem of a job at once, each named by its JSON pointer:
//   * structural problems found by the JSON Schema (valijson), with messages rewritten to say
//     the rule and the value ("must be >= 2, got 1"), unknown fields with the closest known
//     name ("did you mean \"population\"?");
//   * plant-section problems from plant::description_from_json (pointers under /plant);
//   * semantic rules the schema cannot express (bounds ordered, control_period a multiple of
//     dt, unique scenario / optimizer names, parameter and tune names of the chosen
//     controller, metric names, surface segments ordered, ...).
// Each problem is reported once.
//
// Thread safety: every function is reentrant (the compiled schema is built once, on first use,
// and then only read).
#pragma once

#include <functional>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace jobs {

/// One problem with a job: where (a JSON pointer, "" for the whole document) and what is wrong.
struct JobIssue {
  std::string pointer;  ///< e.g. "/optimizers/1/population"
  std::string message;  ///< e.g. "must be >= 2, got 1"
};

/// Thrown by parse() and parse_json_text() when a job is rejected; carries every issue.
/// what() is "FILE: POINTER: MESSAGE" lines joined by newlines.
class JobError : public std::runtime_error {
 public:
  JobError(std::string file, std::vector<JobIssue> issues);
  const std::string& file() const { return file_; }
  const std::vector<JobIssue>& issues() const { return issues_; }

 private:
  std::string file_;
  std::vector<JobIssue> issues_;
};

/// Every problem of `job` (empty when the job is valid). `file` is used in messages only.
/// Never throws on any JSON value (including non-objects).
std::vector<JobIssue> validate(const nlohmann::json& job, const std::string& file = "");

/// Parses JSON text strictly: malformed JSON (with line and column) and duplicate object keys
/// (with their pointer) throw JobError. Never lets a nlohmann exception escape.
nlohmann::json parse_json_text(const std::string& text, const std::string& file = "");

/// The check of one file's text (`file` for messages): its issues (empty: valid); it may throw
/// JobError for them instead.
using FileCheck =
    std::function<std::vector<JobIssue>(const std::string& text, const std::string& file)>;

/// Reads every file (common::read_bounded_file) and checks it with `check` (empty: parse_json_text
/// then validate()); prints one line "FILE: POINTER: MESSAGE" per problem to `err` (missing
/// files and malformed JSON included; POINTER is "(document)" for problems of the whole file).
/// Returns 0 when every file is valid, 2 otherwise. `tuner validate` passes the tuner's whole
/// job check.
int validate_files(const std::vector<std::string>& files, std::ostream& err,
                   const FileCheck& check = {});

/// The job JSON Schema text (draft 7), embedded at build time: `tuner schema` prints it.
const std::string& schema_text();

/// The compiled schema as JSON (parsed once).
const nlohmann::json& schema_json();

/// Damerau-free Levenshtein distance (insert, delete, substitute; each cost 1).
int edit_distance(const std::string& a, const std::string& b);

/// The closest of `candidates` to `word` if its edit distance is <= max(2, |word| / 4);
/// "" if none is close.
/// True when `path` is a relative path that stays below its base: not starting with '/', no
/// ".." component, no '\\' and no NUL (outputs.dir; the service's URDF paths).
bool is_path_below(const std::string& path);

std::string closest_name(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace jobs
