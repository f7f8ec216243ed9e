// Comparison of optimizer runs across one or more campaign records (`tuner compare`):
// per optimizer label over its seeds (and over records of jobs with the same controller),
// order statistics of the final cost, time to a target cost, failures, pairwise
// Mann-Whitney U tests and anytime curves. Statistics are defined in docs/results.md.
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "results/stats.hpp"

namespace results {

struct CompareOptions {
  /// Target cost for "evaluations / wall time to reach"; default: the median final cost over
  /// every run of every optimizer.
  std::optional<double> target_cost;
  /// Runs with final cost >= this (or non-finite) count as failures; default: the records'
  /// failure penalty (record_failure_penalty; the smallest if the records differ).
  std::optional<double> failure_penalty;
  /// Records of different problems (the resolved job without seeds, threads and outputs: so
  /// another budget is another problem, another --seed is not) are refused unless this is
  /// set; then every optimizer label is grouped per problem as "<optimizer> [<job name>]"
  /// ("<job name>#2" when two problems share a name).
  bool allow_mixed = false;
};

/// One run as compared. final_cost = the run's tuning_cost (best gains re-scored on the
/// tuning scenarios, the same draws for every run) if finite, else the summary's best cost.
struct ComparedRun {
  std::string source;  ///< record label (run folder or job name)
  std::string optimizer;
  std::uint64_t seed = 0;
  double final_cost = 0.0;
  std::int64_t evaluations = 0;
  double wall_time_s = 0.0;
  History history;
};

struct OptimizerStats {
  std::string optimizer;
  int runs = 0;
  double median = 0, q1 = 0, q3 = 0, iqr = 0, best = 0, worst = 0;  ///< of final_cost
  int failures = 0;
  int reached = 0;  ///< runs whose history reached the target cost
  /// Medians over the runs that reached the target (NaN if none): evaluations, and wall time
  /// estimated as wall_time_s x evaluations_to_target / evaluations (constant rate).
  double evaluations_to_target = 0, wall_time_to_target_s = 0;
  double median_evaluations = 0;  ///< evaluations used per run (median)
  AnytimeCurve anytime;
};

struct PairwiseTest {
  std::string a, b;        ///< optimizer labels
  MannWhitneyResult test;  ///< on the final costs; U is a's
  /// Vargha-Delaney A12 = U / (n_a n_b): the probability that a run of a ends with a higher
  /// (worse) final cost than a run of b, ties counting half; 0.5 = no difference.
  double a12 = 0.5;
  /// Holm-Bonferroni adjusted p-value over every pair of the comparison (step-down).
  double p_holm = 1.0;
};

/// "negligible" | "small" | "medium" | "large" by |A12 - 0.5| against 0.06, 0.14, 0.21
/// (Vargha and Delaney 2000: A12 = 0.56, 0.64, 0.71).
std::string a12_magnitude(double a12);

/// Holm's step-down adjustment of p-values (any order in, same order out): with the p-values
/// sorted ascending p_(1) <= ... <= p_(m), p~_(i) = max_{j <= i} min(1, (m - j + 1) p_(j)).
std::vector<double> holm_adjust(const std::vector<double>& p);

struct Comparison {
  std::vector<std::string> sources;
  double target_cost = 0.0;
  double failure_penalty = 0.0;
  std::vector<ComparedRun> runs;
  std::vector<OptimizerStats> optimizers;  ///< in order of first appearance
  std::vector<PairwiseTest> tests;         ///< every pair (i < j)
};

/// records: (label, record) pairs, record as load_campaign() returns it. Throws
/// std::invalid_argument if there are no runs, if the records' controller types differ
/// (naming both), or, unless options.allow_mixed, if they come from different jobs or budgets
/// (naming both and the flag that allows it).
Comparison compare_records(const std::vector<std::pair<std::string, nlohmann::json>>& records,
                           const CompareOptions& options = {});

/// Aligned text table for a terminal (optimizers, then the pairwise tests).
std::string comparison_table(const Comparison& comparison);
/// JSON of everything above (non-finite numbers as "inf"/"nan" strings).
nlohmann::json comparison_json(const Comparison& comparison);
/// Self-contained HTML page: the tables and the anytime curves (median with min-max band,
/// log cost axis).
std::string comparison_html(const Comparison& comparison);

}  // namespace results
