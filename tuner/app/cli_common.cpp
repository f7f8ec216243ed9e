#include "cli_common.hpp"

#include "common/read_file.hpp"
#include "results/files.hpp"

#include <unistd.h>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace tuner_cli {

InputError::InputError(std::string file, std::vector<InputIssue> issues)
    : std::runtime_error("invalid input in " + file),
      file_(std::move(file)),
      issues_(std::move(issues)) {}

InputError pointer_error(const std::string& file, const std::invalid_argument& e) {
  const std::string what = e.what();
  const size_t colon = what.find(": ");
  if (colon == std::string::npos || what.empty() || what[0] != '/')
    return InputError(file, {{"", what}});
  return InputError(file, {{what.substr(0, colon), what.substr(colon + 2)}});
}

nlohmann::json read_json_file(const std::string& path) {
  std::string why;
  const std::optional<std::string> text = common::read_bounded_file(path, &why);
  if (!text) throw InputError(path, {{"", why}});
  try {
    return nlohmann::json::parse(*text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path, {{"", std::string("malformed JSON: ") + e.what()}});
  }
}

std::string ros_node_name(const std::string& job_name) {
  std::string n = job_name;
  for (char& c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) c = '_';
  if (n.empty() || std::isdigit(static_cast<unsigned char>(n[0]))) n = "_" + n;
  return n;
}

void write_file_atomically(const std::string& path, const std::string& content) {
  results::write_file_atomically(path, content);
}

std::vector<std::string> q_columns(const plant::Model& model) {
  std::vector<std::string> out;
  const int arm = model.arm_q_offset();
  for (int i = 0; i < static_cast<int>(model.q_names().size()); ++i) {
    const bool metres = (!model.fixed_base() && i < 2) ||
                        (i >= arm && model.prismatic_channel(model.arm_v_offset() + i - arm));
    out.push_back(model.q_names()[static_cast<size_t>(i)] + (metres ? "_m" : "_rad"));
  }
  return out;
}

std::vector<std::string> v_columns(const plant::Model& model) {
  std::vector<std::string> out;
  for (int v = 0; v < model.nv(); ++v)
    out.push_back(model.v_names()[static_cast<size_t>(v)] +
                  (model.prismatic_channel(v) ? "_m_s" : "_rad_s"));
  return out;
}

std::vector<std::string> tau_columns(const plant::Model& model) {
  std::vector<std::string> out;
  for (int v = 0; v < model.nv(); ++v)
    out.push_back(model.tau_names()[static_cast<size_t>(v)] +
                  (model.prismatic_channel(v) ? "_N" : "_Nm"));
  return out;
}

}  // namespace tuner_cli
