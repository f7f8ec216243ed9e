// Gain export: gain set from a record, and each format parsed back.
#include "results/export.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "results/files.hpp"
#include "results/number_format.hpp"
#include "test_support.hpp"

namespace results {
namespace {
using nlohmann::json;

TEST(CanonicalFloat, AlwaysHasADecimalPointAndRoundTrips) {
  EXPECT_EQ(canonical_float(1.0), "1.0");
  EXPECT_EQ(canonical_float(-3.0), "-3.0");
  EXPECT_EQ(canonical_float(0.0), "0.0");
  EXPECT_EQ(canonical_float(0.1), "0.1");
  EXPECT_EQ(canonical_float(1e-05), "1.0e-05");
  EXPECT_EQ(canonical_float(2.5e+20), "2.5e+20");
  EXPECT_EQ(canonical_float(1e22), "1.0e+22");
  EXPECT_EQ(canonical_float(100.0), "100.0");
  for (double v : {0.1, 1.0 / 3.0, 123456.789, 6.02214076e23, 5e-324, -1e-300})
    EXPECT_EQ(std::strtod(canonical_float(v).c_str(), nullptr), v);
  EXPECT_THROW(canonical_float(std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_THROW(canonical_float(std::nan("")), std::invalid_argument);
}

TEST(GainSetFromRecord, DefaultsToTheBestRunAndUsesTheControllerDescription) {
  const json r = test::synthetic_record();
  const GainSet g = gain_set_from_record(r, "", std::nullopt, "runs/fosmc-circle/x");
  EXPECT_EQ(g.controller_type, "fosmc");
  EXPECT_EQ(g.control_period, 1e-3);
  ASSERT_EQ(g.parameters.size(), test::fosmc().parameters().size());
  const auto& info = test::fosmc().parameters();
  for (size_t i = 0; i < info.size(); ++i) {
    EXPECT_EQ(g.parameters[i].name, info[i].name);
    EXPECT_EQ(g.parameters[i].unit, info[i].unit);
  }
  const int ia = test::fosmc().parameter_index("lambda_arm");
  EXPECT_EQ(g.parameters[static_cast<size_t>(ia)].value, 14.5);  // pso seed 2 is best
  EXPECT_TRUE(g.parameters[static_cast<size_t>(ia)].tuned);
  EXPECT_FALSE(g.parameters[0].tuned);
  EXPECT_EQ(g.provenance["seed"], 2);
  EXPECT_EQ(g.provenance["run_folder"], "runs/fosmc-circle/x");
  ASSERT_EQ(g.rbf.size(), static_cast<size_t>(test::fosmc().num_channels()));
  EXPECT_EQ(g.rbf[2].channel, "joint_1");
  EXPECT_EQ(g.rbf[2].inputs(), 1);
  EXPECT_EQ(g.rbf[2].hidden(), 5);
  EXPECT_DOUBLE_EQ(g.rbf[2].weights[4], 0.22);
  ASSERT_TRUE(g.fractional.is_object());
  // The operator settings as recorded: their alpha is the template, not the parameter alpha.
  EXPECT_EQ(g.fractional["alpha"], r["controller"]["fractional"]["alpha"]);
  EXPECT_EQ(g.fractional["h"], 1e-3);
  // A given optimizer / seed.
  EXPECT_EQ(gain_set_from_record(r, "random").provenance["seed"], 2);
  EXPECT_EQ(gain_set_from_record(r, "random", 3).provenance["seed"], 3);
  EXPECT_THROW(gain_set_from_record(r, "nlopt"), std::invalid_argument);
  // Missing pieces are named.
  json broken = r;
  broken.erase("controller");
  try {
    gain_set_from_record(broken);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/controller"), std::string::npos) << e.what();
  }
  broken = r;
  broken["runs"][1]["best_values"].erase(0);
  try {
    gain_set_from_record(broken);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/runs/1/best_values"), std::string::npos) << e.what();
  }
}

// A corrupted record gives no gain file: the gain set must load as the runtime loads it.
TEST(GainSetFromRecord, RefusesARecordWhoseGainsDoNotLoad) {
  const json good = test::synthetic_record();
  auto error = [](const json& record) {
    try {
      gain_set_from_record(record);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  json r = good;
  r["controller"]["type"] = "warp";
  EXPECT_NE(error(r).find("its gains do not load as a gain file: /controller_type: unknown "
                          "controller \"warp\""),
            std::string::npos)
      << error(r);
  r = good;
  r["controller"]["control_period"] = -1.0;
  EXPECT_NE(error(r).find("/control_period: must be finite and > 0"), std::string::npos)
      << error(r);
  r = good;
  for (auto& run : r["runs"]) run["best_values"][0] = 7.0;  // alpha outside [0.1, 1]
  EXPECT_NE(error(r).find("/parameters/0/value: 7 (alpha, -): must be finite and in"),
            std::string::npos)
      << error(r);
}

TEST(GainSetFromRecord, DefaultNetworkWhenNoneWasFitted) {
  json r = test::synthetic_record();
  for (auto& run : r["runs"]) run["best_rbf"] = json::array();
  const GainSet g = gain_set_from_record(r);
  ASSERT_EQ(g.rbf.size(), static_cast<size_t>(test::fosmc().num_channels()));
  EXPECT_EQ(g.rbf[0].centres[0].front(), -2.0);
  EXPECT_EQ(g.rbf[0].centres[0].back(), 2.0);
  EXPECT_EQ(g.rbf[0].weights, std::vector<double>(5, 0.0));
}

TEST(GainJson, RoundTripsExactly) {
  const GainSet g = gain_set_from_record(test::synthetic_record());
  const json file = json::parse(render_gains(g, GainFormat::kJson));
  EXPECT_EQ(file["schema_version"], kGainFileSchemaVersion);
  EXPECT_EQ(file["controller_type"], "fosmc");
  EXPECT_EQ(file["parameters"][0]["name"], "alpha");
  const GainSet back = parse_gain_json(file);
  EXPECT_EQ(gain_json(back), gain_json(g));
  json bad = file;
  bad["parameters"][1].erase("value");
  try {
    parse_gain_json(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/parameters/1/value"), std::string::npos);
  }
  bad = file;
  bad["schema_version"] = kGainFileSchemaVersion + 1;
  EXPECT_THROW(parse_gain_json(bad), std::invalid_argument);
}

/// Tiny YAML reader for the subset ros2_yaml() writes: "key: value" lines, nesting by two
/// spaces, comments. Returns dotted keys -> raw value text.
std::map<std::string, std::string> read_yaml(const std::string& text) {
  std::map<std::string, std::string> out;
  std::vector<std::pair<size_t, std::string>> path;  // indent, key
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t indent = line.find_first_not_of(' ');
    if (indent == std::string::npos || line[indent] == '#') continue;
    EXPECT_EQ(indent % 2, 0u) << line;
    std::string body = line.substr(indent);
    // Strip a trailing comment outside quotes and brackets.
    bool quoted = false;
    for (size_t i = 0; i < body.size(); ++i) {
      if (body[i] == '"') quoted = !quoted;
      if (!quoted && body[i] == '#' && i > 0 && body[i - 1] == ' ') {
        body = body.substr(0, i);
        break;
      }
    }
    while (!body.empty() && body.back() == ' ') body.pop_back();
    const size_t colon = body.find(": ");
    while (!path.empty() && path.back().first >= indent) path.pop_back();
    std::string prefix;
    for (const auto& [i, k] : path) prefix += k + ".";
    if (colon == std::string::npos) {
      EXPECT_EQ(body.back(), ':') << line;
      path.emplace_back(indent, body.substr(0, body.size() - 1));
    } else {
      out[prefix + body.substr(0, colon)] = body.substr(colon + 2);
    }
  }
  return out;
}

TEST(Ros2Yaml, NodeParametersWithCanonicalFloats) {
  const GainSet g = gain_set_from_record(test::synthetic_record());
  const std::string y = ros2_yaml(g, "fosmc_controller");
  EXPECT_NE(y.find("\nfosmc_controller:\n  ros__parameters:\n    controller_type: \"fosmc\"\n"),
            std::string::npos)
      << y;
  const auto kv = read_yaml(y);
  for (const auto& p : g.parameters) {
    const std::string key = "fosmc_controller.ros__parameters." + p.name;
    ASSERT_TRUE(kv.count(key)) << key << "\n" << y;
    const std::string v = kv.at(key);
    EXPECT_NE(v.find_first_of(".e"), std::string::npos) << key << " = " << v;
    EXPECT_NE(v.find('.'), std::string::npos) << "canonical float has a point: " << v;
    EXPECT_EQ(std::strtod(v.c_str(), nullptr), p.value) << key;
  }
  const std::string f = "fosmc_controller.ros__parameters.fractional.";
  EXPECT_EQ(kv.at(f + "method"), "\"sum_of_exponentials\"");
  EXPECT_EQ(kv.at(f + "memory_length"), "1000") << "integers stay integers";
  EXPECT_EQ(kv.at(f + "h"), "0.001");
  EXPECT_EQ(kv.at(f + "caputo"), "true");
  const std::string rbf = "fosmc_controller.ros__parameters.rbf.joint_1.";
  EXPECT_EQ(kv.at(rbf + "centres"), "[-2.0, -1.0, 0.0, 1.0, 2.0]");
  EXPECT_EQ(kv.at(rbf + "inputs"), "1");
  EXPECT_EQ(kv.at("fosmc_controller.ros__parameters.rbf.channels").substr(0, 11), "[\"wheel_r\",");
  // Default node name, wildcard, and bad names.
  EXPECT_EQ(ros2_yaml(g).find("\nfosmc:\n  ros__parameters:\n") != std::string::npos, true);
  EXPECT_NE(ros2_yaml(g, "/**").find("\n/**:\n"), std::string::npos);
  EXPECT_THROW(ros2_yaml(g, "bad name"), std::invalid_argument);
  GainSet inf = g;
  inf.parameters[1].value = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ros2_yaml(inf), std::invalid_argument);
}

// Compiles dir/main.c as C99 (-Wall -Wextra -Werror), runs it and returns its output; checks
// that it also compiles as C++17.
std::string compile_and_run_c(const std::filesystem::path& dir) {
  const std::string d = dir.string();
  EXPECT_EQ(std::system(("cc -std=c99 -Wall -Wextra -Werror -o " + d + "/c_prog " + d +
                         "/main.c && " + d + "/c_prog > " + d + "/out.txt")
                            .c_str()),
            0);
  EXPECT_EQ(
      std::system(
          ("c++ -std=c++17 -Wall -Wextra -Werror -fsyntax-only -x c++ " + d + "/main.c").c_str()),
      0);
  return read_file(dir / "out.txt");
}

TEST(CHeader, CompilesAsCAndCppAndHoldsTheValues) {
  GainSet g = gain_set_from_record(test::synthetic_record(), "", std::nullopt, "runs/a*/b");
  g.parameters[0].description = "nasty */ comment";
  const std::string h = c_header(g);  // "*/" in the folder name must not end the comment
  EXPECT_NE(h.find("#ifndef TUNER_GAINS_FOSMC_H"), std::string::npos);
  EXPECT_NE(h.find("generated from runs/a* /b by tuner 0.1.0, job hash 0123456789abcdef"),
            std::string::npos)
      << h;
  const auto dir = test::temp_dir("header");
  write_file_atomically(dir / "gains.h", h);
  const int ia = test::fosmc().parameter_index("lambda_arm");
  write_file_atomically(dir / "main.c",
                        "#include <stdio.h>\n#include \"gains.h\"\n#include \"gains.h\"\n"
                        "int main(void) { printf(\"%.17g %.17g %.17g %d\\n\", fosmc_k_arm, "
                        "fosmc_rbf_joint_1_weights[4], fosmc_fractional_h, "
                        "fosmc_fractional_memory_length); return 0; }\n");
  const std::string out = compile_and_run_c(dir);
  const double k_arm =
      g.parameters[static_cast<size_t>(test::fosmc().parameter_index("k_arm"))].value;
  char expect[128];
  std::snprintf(expect, sizeof expect, "%.17g %.17g %.17g %d\n", k_arm, g.rbf[2].weights[4], 1e-3,
                1000);
  EXPECT_EQ(out, expect);
  (void)ia;
}

// Two gain sets in one translation unit: a --prefix names each set's symbols and include
// guard; the float variant holds every value rounded to the nearest float (C and C++,
// -Wall -Wextra -Werror). A prefix that is not a C identifier is refused.
TEST(GainHeader, PrefixesKeepTwoSetsApartAndFloatConstantsRoundEachValue) {
  const GainSet g = gain_set_from_record(test::synthetic_record());
  const std::string left = c_header(g, {"left_arm", false});
  const std::string right = c_header(g, {"right_arm", true});
  EXPECT_NE(left.find("#ifndef TUNER_GAINS_LEFT_ARM_H"), std::string::npos);
  EXPECT_NE(right.find("static const float right_arm_k_arm TUNER_GAINS_UNUSED = "),
            std::string::npos)
      << right;
  EXPECT_THROW(c_header(g, {"left-arm", false}), std::invalid_argument);
  EXPECT_THROW(c_header(g, {"9lives", false}), std::invalid_argument);
  const auto dir = test::temp_dir("two_headers");
  write_file_atomically(dir / "left.h", left);
  write_file_atomically(dir / "right.h", right);
  write_file_atomically(dir / "main.c",
                        "#include <stdio.h>\n#include \"left.h\"\n#include \"right.h\"\n"
                        "int main(void) { printf(\"%.17g %.17g %.17g\\n\", left_arm_k_arm, "
                        "(double)right_arm_k_arm, (double)right_arm_rbf_joint_1_weights[4]); "
                        "return 0; }\n");
  const std::string out = compile_and_run_c(dir);
  const double k_arm =
      g.parameters[static_cast<size_t>(test::fosmc().parameter_index("k_arm"))].value;
  char expect[128];
  std::snprintf(expect, sizeof expect, "%.17g %.17g %.17g\n", k_arm,
                static_cast<double>(static_cast<float>(k_arm)),
                static_cast<double>(static_cast<float>(g.rbf[2].weights[4])));
  EXPECT_EQ(out, expect);
}

TEST(GainCsv, NameValueUnit) {
  GainSet g;
  g.controller_type = "pid";
  g.parameters = {{"kp", 2.0, "N m/rad", "", true},
                  {"ki", 0.1, "N m/(rad s)", "", false},
                  {"odd", 1e-05, "a,b", "", false}};
  g.control_period = 2e-3;
  g.settings = {{"feedforward", "gravity"}, {"fuzzy_kp_rules", {1, -1}}};
  EXPECT_EQ(gain_csv(g),
            "name,value,unit\nkp,2,N m/rad\nki,0.1,N m/(rad s)\nodd,1e-05,\"a,b\"\n"
            "schema_version,3,\ncontroller_type,pid,\ncontrol_period,0.002,s\n"
            "settings.feedforward,gravity,\nsettings.fuzzy_kp_rules[0],1,\n"
            "settings.fuzzy_kp_rules[1],-1,\n");
  EXPECT_EQ(gain_format_from_string("yaml"), GainFormat::kRos2);
  EXPECT_EQ(gain_file_name(GainFormat::kHeader), "gains.h");
  EXPECT_THROW(gain_format_from_string("xml"), std::invalid_argument);
}

}  // namespace
}  // namespace results
