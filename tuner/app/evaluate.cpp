// `tuner evaluate JOB`: the job's objective as a service for outside optimizers (Optuna,
// scripts): candidate parameter sets in, costs out, one JSON line each (docs/optimizers.md
// "Outside optimizers").
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "campaign_runner.hpp"
#include "cli_common.hpp"
#include "tuner/campaign.hpp"
#include "tuner/evaluator.hpp"
#include "tuner/rollout.hpp"

namespace tuner_cli {

using nlohmann::json;

namespace {

json scores_json(const std::vector<tuner::ScenarioScore>& scores) {
  json a = json::array();
  for (const auto& s : scores)
    a.push_back({{"scenario", s.scenario},
                 {"cost", s.cost},
                 {"completed", s.result.completed()},
                 {"stop_reason", tuner::to_string(s.result.reason)},
                 {"metrics", json::parse(tuner::to_json(s.result))["metrics"]}});
  return a;
}

// The tuned vector of one candidate line: every tuned parameter by name, within its bounds.
Eigen::VectorXd candidate(const json& j, const tuner::Evaluator& ev) {
  if (!j.is_object())
    throw std::invalid_argument("a candidate is a JSON object {\"name\": value, ...}");
  const auto& names = ev.tuned_names();
  Eigen::VectorXd x(static_cast<Eigen::Index>(names.size()));
  for (const auto& [key, value] : j.items()) {
    if (std::find(names.begin(), names.end(), key) == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      throw std::invalid_argument("\"" + key + "\" is not a tuned parameter of the job (" + list +
                                  ")");
    }
  }
  for (size_t k = 0; k < names.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    if (!j.contains(names[k])) throw std::invalid_argument("\"" + names[k] + "\" is missing");
    const json& v = j[names[k]];
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw std::invalid_argument("\"" + names[k] + "\" must be a finite number, got " + v.dump());
    x(i) = v.get<double>();
    if (x(i) < ev.bounds().lower(i) || x(i) > ev.bounds().upper(i))
      throw std::invalid_argument("\"" + names[k] + "\" = " + v.dump() +
                                  " is outside its bounds [" + json(ev.bounds().lower(i)).dump() +
                                  ", " + json(ev.bounds().upper(i)).dump() + "]");
  }
  return x;
}

// Lines of standard input in batches: next() waits for one complete line (or the end of the
// input), then takes every further complete line that has already arrived, up to `max`, without
// waiting for more. So a client that sends one candidate and waits for its answer gets it at
// once, and lines piped in together are evaluated together. Reads the descriptor itself: a
// stdio buffer would hide lines from poll().
class LineBatches {
 public:
  explicit LineBatches(size_t max) : max_(max) {}
  bool next(std::vector<std::string>* lines) {
    lines->clear();
    while (lines->size() < max_) {
      if (take(lines)) continue;
      if (eof_) break;
      if (!lines->empty() && !readable_now()) break;  // no more now: evaluate what is here
      fill();                                         // blocks only when the batch is still empty
    }
    if (eof_ && lines->size() < max_ && !buffer_.empty()) {  // a last line without a newline
      lines->push_back(buffer_);
      buffer_.clear();
    }
    return !lines->empty();
  }

 private:
  bool take(std::vector<std::string>* lines) {
    const size_t nl = buffer_.find('\n', scanned_);
    if (nl == std::string::npos) {
      scanned_ = buffer_.size();
      return false;
    }
    lines->push_back(buffer_.substr(0, nl));
    buffer_.erase(0, nl + 1);
    scanned_ = 0;
    return true;
  }
  static bool readable_now() {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    return ::poll(&p, 1, 0) > 0;
  }
  void fill() {
    char chunk[65536];
    for (;;) {
      const ssize_t n = ::read(STDIN_FILENO, chunk, sizeof chunk);
      if (n > 0) {
        buffer_.append(chunk, static_cast<size_t>(n));
        return;
      }
      if (n == 0) {
        eof_ = true;
        return;
      }
      if (errno != EINTR)
        throw std::runtime_error(std::string("reading standard input: ") + std::strerror(errno));
    }
  }
  size_t max_;
  std::string buffer_;
  size_t scanned_ = 0;
  bool eof_ = false;
};

}  // namespace

int run_evaluate(const EvaluateOptions& o) {
  JobOverrides over;
  over.threads = o.threads;
  const PreparedJob pj = load_job_file(o.job_path, over);
  tuner::Evaluator ev(pj.problem, pj.job.threads);
  // The draws of the final scoring of the run with this seed: a run's best gains get exactly
  // its tuning_cost (and validation_cost).
  const std::uint64_t run = o.seed ? *o.seed : pj.job.seeds.front();
  if (pj.job.rbf_fit.mode != jobs::RbfFitSpec::Mode::kNone)
    std::cerr << "tuner evaluate: note: the job fits the RBF weights (rbf_fit), which a run's "
                 "final scoring uses; candidates here run with the job's initial networks\n";
  std::cerr << "tuner evaluate: " << pj.problem.controller_type << ", tuned parameters";
  for (const auto& n : ev.tuned_names()) std::cerr << " " << n;
  std::cerr << "; draws of the final scoring of seed " << run
            << "; one JSON object per line on stdin\n";
  // Candidates that arrive together are scored together: every (candidate, scenario) pair in
  // parallel (Evaluator::score_many, each result exactly score()'s); answers keep the order.
  LineBatches input(static_cast<size_t>(o.batch));
  std::vector<std::string> lines;
  long n = 0, batches = 0, scored = 0;
  while (input.next(&lines)) {
    std::vector<json> out(lines.size());  // null for a blank line: no answer
    std::vector<controllers::Params> params;
    std::vector<size_t> which;  // line of each parameter set
    for (size_t l = 0; l < lines.size(); ++l) {
      ++n;
      if (lines[l].find_first_not_of(" \t\r") == std::string::npos) continue;
      out[l] = {{"line", n}};
      try {
        controllers::Params p = ev.params_for(candidate(json::parse(lines[l]), ev));
        std::string why;  // within the bounds, but a combination the controller refuses
        if (!ev.controller().IsValid(p, &why)) throw std::invalid_argument(why);
        params.push_back(std::move(p));
        which.push_back(l);
      } catch (const json::parse_error& e) {
        out[l]["error"] = std::string("malformed JSON: ") + e.what();
      } catch (const std::invalid_argument& e) {
        out[l]["error"] = e.what();
      }
    }
    if (!params.empty()) {
      ++batches;
      scored += static_cast<long>(params.size());
      std::vector<double> costs, held;
      const auto tuning =
          ev.score_many(params, pj.problem.scenarios, run, tuner::kFinalScoreBatch, &costs);
      std::vector<std::vector<tuner::ScenarioScore>> held_out;
      if (o.held_out && !pj.problem.validation.empty())
        held_out =
            ev.score_many(params, pj.problem.validation, run, tuner::kFinalScoreBatch, &held);
      for (size_t c = 0; c < params.size(); ++c) {
        json& j = out[which[c]];
        j["cost"] = costs[c];
        j["scenarios"] = scores_json(tuning[c]);
        if (!held_out.empty()) {
          j["held_out"] = scores_json(held_out[c]);
          j["held_out_cost"] = held[c];
        }
      }
    }
    for (const json& answer : out)
      if (!answer.is_null())
        std::cout << answer.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
    std::cout << std::flush;
  }
  std::cerr << "tuner evaluate: " << scored << " candidates scored in " << batches << " batches\n";
  return 0;
}

}  // namespace tuner_cli
