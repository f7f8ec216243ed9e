// Reading the tree's JSON files in the jobs tests (strict parser: duplicate keys rejected).
#pragma once

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "jobs/validate.hpp"

namespace jobs_test {

/// The source tree (TUNER_SOURCE_DIR of the test build).
inline const std::filesystem::path kSource = TUNER_SOURCE_DIR;

/// A JSON file parsed with jobs::parse_json_text (throws jobs::JobError on malformed JSON).
inline nlohmann::json read_json(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return jobs::parse_json_text(ss.str(), p.string());
}

}  // namespace jobs_test
