// `tuner compare` and `tuner export`: read run folders, print tables / gain files.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "cli_common.hpp"
#include "results/compare.hpp"
#include "results/export.hpp"
#include "results/files.hpp"
#include "results/record.hpp"

namespace tuner_cli {

int run_compare(const std::vector<std::string>& runs, double target, bool json_output,
                const std::string& html_path, bool allow_mixed) {
  std::vector<std::pair<std::string, nlohmann::json>> records;
  std::vector<std::filesystem::path> seen;  // canonical folders: runs/<job>/latest is a link
  auto first_time = [&](const std::filesystem::path& p) {
    std::error_code ec;
    auto c = std::filesystem::weakly_canonical(p, ec);
    if (ec || c.empty()) c = std::filesystem::absolute(p);
    if (std::find(seen.begin(), seen.end(), c) != seen.end()) return false;
    seen.push_back(c);
    return true;
  };
  for (const auto& r : runs) {
    if (!std::filesystem::exists(r))
      throw InputError(r, {{"", "no such run folder or result.json"}});
    // A job folder (runs/<job>) holds several run folders: take each.
    const std::filesystem::path p(r);
    if (std::filesystem::is_directory(p) && !std::filesystem::exists(p / "result.json")) {
      std::vector<std::filesystem::path> folders;
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (std::filesystem::exists(e.path() / "result.json")) folders.push_back(e.path());
      std::sort(folders.begin(), folders.end());  // a fixed order, the link after its target
      for (const auto& f : folders)
        if (first_time(f)) records.emplace_back(f.string(), results::load_campaign(f));
    } else if (first_time(std::filesystem::is_directory(p) ? p : p.parent_path())) {
      records.emplace_back(r, results::load_campaign(p));
    }
  }
  if (records.empty())
    throw InputError(runs.front(), {{"", "no finished run (result.json) found"}});
  results::CompareOptions opt;
  if (std::isfinite(target)) opt.target_cost = target;
  opt.allow_mixed = allow_mixed;
  const results::Comparison c = results::compare_records(records, opt);
  if (json_output)
    std::cout << results::comparison_json(c).dump(2) << "\n";
  else
    std::cout << results::comparison_table(c);
  if (!html_path.empty()) write_file_atomically(html_path, results::comparison_html(c));
  return 0;
}

int run_export(const std::string& run, const std::string& format, const std::string& optimizer,
               std::optional<std::uint64_t> seed, const std::string& node_name,
               const results::HeaderOptions& header) {
  if (!std::filesystem::exists(run))
    throw InputError(run, {{"", "no such run folder or result.json"}});
  const nlohmann::json record = results::load_campaign(run);
  const results::GainFormat fmt = results::gain_format_from_string(format);
  const results::GainSet g = results::gain_set_from_record(record, optimizer, seed, run);
  // The node as `tuner run` names it in gains.yaml: the job name, sanitised (a job name may
  // hold '-' and '.', a ROS name may not), unless given.
  const std::string job =
      record.value("job", nlohmann::json::object()).value("name", std::string("job"));
  std::cout << results::render_gains(g, fmt, node_name.empty() ? ros_node_name(job) : node_name,
                                     header);
  return 0;
}

}  // namespace tuner_cli
