// Runtime gain library (controllers/runtime.hpp): loading a gain file by name, the step API
// against the plain Controller (an independent path to the same torques), zero allocations per
// step, float32 rounding, and one test per kind of bad file naming the JSON pointer.
// This executable replaces the global operator new with a counting one
// (tests/support/counting_new.hpp).
#include "controllers/runtime.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "../support/counting_new.hpp"
#include "plant/model.hpp"
#include "plant/model_json.hpp"

namespace controllers {
namespace {

using nlohmann::json;

const plant::Model& model() {
  static const plant::Model m(plant::default_description());
  return m;
}

// A gain file as results::gain_json writes it: RBF-FOSMC with sat switching, every parameter
// away from its default, listed in REVERSE order (loading goes by name), fitted-looking RBF
// constants that are not float-representable.
json gain_file() {
  ControllerSettings s;
  s.rbf.enabled = true;
  s.rbf.input = RbfInput::kSlidingVariable;  // one-row centres below
  const auto c = make_controller("fosmc", model(), s);
  json params = json::array();
  const auto& infos = c->parameters();
  for (size_t i = infos.size(); i-- > 0;) {
    const double v = infos[i].default_value * (1.0 + 0.1 / 3.0 * static_cast<double>(i + 1));
    params.push_back({{"name", infos[i].name}, {"value", std::min(v, infos[i].upper)}});
  }
  json rbf = json::array();
  const auto names = channel_names(model());
  for (size_t ch = 0; ch < names.size(); ++ch) {
    json w = json::array(), centres = json::array();
    for (int j = 0; j < 5; ++j) {
      w.push_back(0.1 * static_cast<double>(j) - 0.3 + 0.01 * static_cast<double>(ch));
      centres.push_back(-2.0 + 1.1 * j);
    }
    rbf.push_back({{"channel", names[ch]},
                   {"centres", json::array({centres})},
                   {"widths", {0.7, 0.9, 1.1, 1.3, 1.5}},
                   {"weights", w}});
  }
  FractionalSettings f = s.fractional;
  f.h = s.control_period;
  f.alpha = 0.85;
  return {{"schema_version", 3},
          {"controller_type", "fosmc"},
          {"control_period", s.control_period},
          {"parameters", params},
          {"rbf", rbf},
          {"fractional", fractional_settings_json(f)},
          {"settings", {{"rbf", {{"input", "sliding_variable"}}}, {"switching", "sat"}}},
          {"plant", plant::description_to_json(model().description())},
          {"plant_hash", plant::description_hash(model().description())},
          {"provenance", json::object()}};
}

// A smooth, deterministic sequence of measurements and references (no plant: the controller
// only sees numbers).
void fill(int k, const plant::Model& m, Measurement* x, Reference* r) {
  const double t = 1e-3 * k;
  x->t = t;
  for (int i = 0; i < m.nq(); ++i) x->q(i) = 0.05 * std::sin(3.0 * t + i) + (i == 0 ? 0.5 * t : 0);
  for (int i = 0; i < m.nv(); ++i) x->eta(i) = 0.2 * std::cos(2.0 * t + 0.5 * i);
  r->base.p = Eigen::Vector2d(0.5 * t, 0.0);
  r->base.heading = 0.0;
  r->base.speed = 0.5;
  for (int j = 0; j < m.num_links(); ++j) {
    r->arm_q(j) = 0.3 + 0.1 * j;
    r->arm_qd(j) = 0.0;
    r->arm_qdd(j) = 0.0;
  }
}

TEST(RuntimeController, LoadsParametersByNameRbfConstantsAndSettings) {
  const json file = gain_file();
  const RuntimeController rt = RuntimeController::from_json(file, model());
  const Controller& c = rt.controller();
  EXPECT_EQ(c.type(), "fosmc");
  EXPECT_EQ(c.settings().switching, SwitchingFunction::kSat);
  EXPECT_TRUE(c.settings().rbf.enabled);
  EXPECT_EQ(c.settings().fractional.method, FractionalSettings::SumOfExponentials);
  EXPECT_EQ(rt.control_period(), 1e-3);
  for (const auto& p : file["parameters"]) {
    const int idx = c.parameter_index(p["name"]);
    ASSERT_GE(idx, 0);
    EXPECT_EQ(rt.params().values[static_cast<size_t>(idx)], p["value"].get<double>()) << p;
  }
  ASSERT_EQ(rt.params().rbf.size(), 5u);
  for (size_t ch = 0; ch < 5; ++ch) {
    const json& f = file["rbf"][ch];
    const RbfParams& p = rt.params().rbf[ch];
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(p.centres(0, j), f["centres"][0][j].get<double>());
      EXPECT_EQ(p.widths(j), f["widths"][j].get<double>());
      EXPECT_EQ(p.initial_weights(j), f["weights"][j].get<double>());
    }
  }
}

TEST(RuntimeController, AlphaAtItsUpperBoundLoadsAndSteps) {
  // A tuned alpha of 1 (the parameter's upper bound): the FOSMC's terms then run at orders 0,
  // which the sum-of-exponentials operator represents exactly. Older files also carry the
  // parameter alpha in fractional.alpha, where it is only a template.
  json file = gain_file();
  for (auto& p : file["parameters"])
    if (p["name"] == "alpha") p["value"] = 1.0;
  file["fractional"]["alpha"] = 1.0;
  RuntimeController rt = RuntimeController::from_json(file, model());
  EXPECT_EQ(rt.params().values[static_cast<size_t>(rt.controller().parameter_index("alpha"))], 1.0);
  Measurement x = Measurement::zeros(model());
  Reference r = Reference::zeros(model());
  for (int k = 0; k < 50; ++k) {
    fill(k, model(), &x, &r);
    EXPECT_TRUE(rt.step(x, r).allFinite()) << "step " << k;
  }
  // A file whose operator fields are wrong still fails, naming them.
  json bad = file;
  bad["fractional"]["soe_tolerance"] = 0.5;
  EXPECT_THROW(RuntimeController::from_json(bad, model()), std::invalid_argument);
}

// A schema_version 1 file holds the settings as its job wrote them ({"rbf": true}) and no
// ki_arm: it loads with the defaults of that version (no integral action, the network of s,
// leakage 0, bound 50, output scale 100), not with today's.
TEST(RuntimeController, Version1FilesLoadWithTheDefaultsOfVersion1) {
  json file = gain_file();
  file["schema_version"] = 1;
  file["settings"] = {{"rbf", true}, {"switching", "sat"}};
  json& params = file["parameters"];
  for (size_t i = 0; i < params.size(); ++i)
    if (params[i]["name"] == "ki_arm") params.erase(i);
  const RuntimeController rt = RuntimeController::from_json(file, model());
  const ControllerSettings& s = rt.controller().settings();
  EXPECT_FALSE(s.integral_action);
  EXPECT_EQ(s.rbf.input, RbfInput::kSlidingVariable);
  EXPECT_EQ(s.rbf.leakage, 0.0);
  EXPECT_EQ(s.rbf.weight_norm_bound, 50.0);
  EXPECT_EQ(s.rbf.output_scale, 100.0);
  EXPECT_EQ(s.mpc.max_base_acceleration, 3.0);
  EXPECT_EQ(s.switching, SwitchingFunction::kSat);
  EXPECT_EQ(rt.controller().parameter_index("ki_arm"), -1);
}

TEST(RuntimeController, StepGivesTheTorquesOfThePlainControllerAndResetRestarts) {
  RuntimeController rt = RuntimeController::from_json(gain_file(), model());
  // Independent path: the same controller built by hand with the same settings and params.
  ControllerSettings s;
  s.rbf.enabled = true;
  s.rbf.input = RbfInput::kSlidingVariable;
  s.switching = SwitchingFunction::kSat;
  const auto c = make_controller("fosmc", model(), s);
  auto state = c->make_state(rt.params());
  ControlInput in = ControlInput::zeros(model());
  plant::VecV tau;
  Measurement x = Measurement::zeros(model());
  Reference r = Reference::zeros(model());
  rt.reset(x);
  std::vector<plant::VecV> first;
  for (int k = 0; k < 400; ++k) {
    fill(k, model(), &x, &r);
    in.t = x.t;
    in.q = x.q;
    in.eta = x.eta;
    in.base = r.base;
    for (int j = 0; j < model().num_links(); ++j) {
      in.q_ref(model().arm_v_offset() + j) = r.arm_q(j);
      in.qd_ref(model().arm_v_offset() + j) = r.arm_qd(j);
      in.qdd_ref(model().arm_v_offset() + j) = r.arm_qdd(j);
    }
    c->compute(*state, in, tau);
    const plant::VecV& out = rt.step(x, r);
    ASSERT_TRUE(out.allFinite());
    for (int i = 0; i < model().nv(); ++i) ASSERT_EQ(out(i), tau(i)) << "step " << k;
    first.push_back(out);
  }
  EXPECT_EQ(rt.steps(), 400);
  rt.reset(Measurement::zeros(model()));
  EXPECT_EQ(rt.steps(), 0);
  for (int k = 0; k < 400; ++k) {
    fill(k, model(), &x, &r);
    const plant::VecV& out = rt.step(x, r);
    for (int i = 0; i < model().nv(); ++i) ASSERT_EQ(out(i), first[k](i)) << "after reset " << k;
  }
}

TEST(RuntimeController, StepDoesNotAllocate) {
  for (const char* method : {"grunwald_letnikov", "sum_of_exponentials", "oustaloup"}) {
    json file = gain_file();
    file["fractional"]["method"] = method;
    RuntimeController rt = RuntimeController::from_json(file, model());
    Measurement x = Measurement::zeros(model());
    Reference r = Reference::zeros(model());
    rt.reset(x);
    const long before = test_support::allocation_count();
    double sum = 0.0;
    for (int k = 0; k < 2000; ++k) {
      fill(k, model(), &x, &r);
      sum += rt.step(x, r).sum();
    }
    EXPECT_EQ(test_support::allocation_count() - before, 0) << method;
    EXPECT_TRUE(std::isfinite(sum)) << method;
  }
}

TEST(RuntimeController, Float32RoundsEveryParameterAndRbfConstant) {
  const json file = gain_file();
  const RuntimeController d = RuntimeController::from_json(file, model());
  const RuntimeController f = RuntimeController::from_json(file, model(), GainPrecision::kFloat32);
  auto as_float = [](double v) { return static_cast<double>(static_cast<float>(v)); };
  int changed = 0;
  for (size_t i = 0; i < d.params().values.size(); ++i) {
    EXPECT_EQ(f.params().values[i], as_float(d.params().values[i]));
    changed += f.params().values[i] != d.params().values[i];
  }
  EXPECT_GT(changed, 0);  // the fixture's values are not float-representable
  for (size_t ch = 0; ch < d.params().rbf.size(); ++ch)
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(f.params().rbf[ch].centres(0, j), as_float(d.params().rbf[ch].centres(0, j)));
      EXPECT_EQ(f.params().rbf[ch].widths(j), as_float(d.params().rbf[ch].widths(j)));
      EXPECT_EQ(f.params().rbf[ch].initial_weights(j),
                as_float(d.params().rbf[ch].initial_weights(j)));
    }
  EXPECT_EQ(f.control_period(), d.control_period());  // the loop period stays exact
}

TEST(RuntimeController, EmptyRbfMeansTheDefaultNetworkAndPlainControllersNeedNoFractional) {
  json file = gain_file();
  file["rbf"] = json::array();
  const RuntimeController rt = RuntimeController::from_json(file, model());
  EXPECT_TRUE(rt.params().rbf.empty());
  // A PID gain file: no fractional block, no settings (a file of the first schema_version 1).
  const auto pid = make_controller("pid", model());
  json params = json::array();
  for (const auto& p : pid->parameters())
    params.push_back({{"name", p.name}, {"value", p.default_value}});
  const json pf = {{"schema_version", 1},
                   {"controller_type", "pid"},
                   {"control_period", 0.002},
                   {"parameters", params},
                   {"fractional", nullptr}};
  const RuntimeController p = RuntimeController::from_json(pf, model());
  EXPECT_EQ(p.control_period(), 0.002);
  EXPECT_EQ(p.params().values, pid->default_params().values);
}

// --- bad files: every error names the field --------------------------------------------------

std::string load_error(const json& file) {
  try {
    RuntimeController::from_json(file, model());
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

struct BadCase {
  const char* what;
  std::function<void(json&)> mutate;
  const char* expected;  // start of the message
};

TEST(RuntimeController, BadFilesNameTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<BadCase> cases = {
      {"not an object", [](json& f) { f = json::array(); }, ": a gain file must be a JSON object"},
      {"wrong version", [](json& f) { f["schema_version"] = 4; },
       "/schema_version: expected 1 to 3, got 4"},
      {"no plant", [](json& f) { f.erase("plant"); }, "/plant: missing"},
      {"bad plant", [](json& f) { f["plant"]["arm"]["links"][0]["mass"] = -1.0; },
       "/plant/arm/links/0/mass: "},
      {"plant hash edited", [](json& f) { f["plant_hash"] = "0000000000000000"; },
       "/plant_hash: \"0000000000000000\" does not match /plant"},
      {"plant edited", [](json& f) { f["plant"]["gravity"] = 9.8; }, "/plant_hash: "},
      {"no version", [](json& f) { f.erase("schema_version"); }, "/schema_version: missing"},
      {"unknown controller", [](json& f) { f["controller_type"] = "lqr"; },
       "/controller_type: unknown controller \"lqr\"; allowed: fosmc"},
      {"period", [](json& f) { f["control_period"] = -1e-3; }, "/control_period: must be > 0"},
      {"missing parameter", [](json& f) { f["parameters"].erase(0); },
       "/parameters: missing parameter \"k_th\""},
      {"unknown parameter", [](json& f) { f["parameters"][2]["name"] = "gain"; },
       "/parameters/2/name: \"gain\" is not a parameter of fosmc"},
      {"twice", [](json& f) { f["parameters"][1]["name"] = f["parameters"][0]["name"]; },
       "/parameters/1/name: \"k_th\" is given twice"},
      {"missing value", [](json& f) { f["parameters"][3].erase("value"); },
       "/parameters/3/value: missing"},
      {"string value", [](json& f) { f["parameters"][3]["value"] = "12"; },
       "/parameters/3/value: must be a finite number, got \"12\""},
      {"NaN value", [nan](json& f) { f["parameters"][3]["value"] = nan; },
       "/parameters/3/value: must be a finite number"},
      {"out of range", [](json& f) { f["parameters"].back()["value"] = 2.0; },  // alpha
       "/parameters/9/value: 2 (alpha, -): must be finite and in [0.1, 1]"},
      {"rbf count", [](json& f) { f["rbf"].erase(4); }, "/rbf: expected 5 channels"},
      {"rbf channel order", [](json& f) { std::swap(f["rbf"][0], f["rbf"][1]); },
       "/rbf/0/channel: expected \"wheel_r\", got \"wheel_l\""},
      {"rbf weights size", [](json& f) { f["rbf"][2]["weights"].erase(0); },
       "/rbf/2/weights: expected 5 entries (hidden), got 4"},
      {"rbf centre row", [](json& f) { f["rbf"][2]["centres"][0].erase(0); },
       "/rbf/2/centres/0: expected 5 entries (hidden), got 4"},
      {"rbf inputs", [](json& f) { f["rbf"][1]["centres"].push_back(f["rbf"][1]["centres"][0]); },
       "/rbf/1/centres: expected 1 rows (network inputs), got 2"},
      {"rbf hidden",
       [](json& f) {
         f["settings"]["rbf"] = {{"hidden", 4}, {"input", "sliding_variable"}};
       },
       "/rbf/0/widths: expected 4 entries (settings.rbf.hidden), got 5"},
      {"rbf width", [](json& f) { f["rbf"][3]["widths"][2] = -1.0; },
       "/rbf/3/widths/2: must be > 0"},
      {"rbf without network", [](json& f) { f["settings"]["rbf"] = false; },
       "/rbf: 5 channels given, but the controller has no RBF network"},
      {"fractional h", [](json& f) { f["fractional"]["h"] = 2e-3; },
       "/fractional/h: expected the control period 0.001 s, got 0.002"},
      {"fractional method", [](json& f) { f["fractional"]["method"] = "euler"; },
       "/fractional/method: \"euler\" is not one of grunwald_letnikov, oustaloup"},
      {"fractional missing", [](json& f) { f["fractional"] = nullptr; },
       "/fractional: missing: a fosmc controller needs"},
      {"fractional field", [](json& f) { f["fractional"].erase("caputo"); },
       "/fractional/caputo: missing"},
      {"settings field", [](json& f) { f["settings"]["colour"] = "red"; },
       "/settings/colour: unknown field; allowed: rbf, surface"},
      {"settings type",
       [](json& f) {
         f["settings"]["rbf"] = {{"hidden", "5"}};
       },
       "/settings/rbf/hidden: must be an integer, got \"5\""},
      {"settings name", [](json& f) { f["settings"]["switching"] = "relay"; },
       "/settings/switching: \"relay\" is not one of sgn, sign, sat, tanh"},
      {"settings range",
       [](json& f) {
         f["settings"]["rbf"] = {{"learning_rate", -1.0}};
       },
       "/settings: controller \"fosmc\": settings.rbf.learning_rate"},
  };
  for (const auto& c : cases) {
    json f = gain_file();
    c.mutate(f);
    const std::string msg = load_error(f);
    EXPECT_EQ(msg.rfind(c.expected, 0), 0u) << c.what << ": got \"" << msg << "\"";
  }
}

// The plant a gain file was tuned on: loading without a model builds that plant; a model that
// differs in one coefficient is refused naming the field and both values, unless another plant
// is allowed explicitly; a file without a plant (schema_version 2) cannot be checked.
TEST(RuntimeController, RefusesAnotherNominalPlantUnlessAllowed) {
  const json file = gain_file();
  const RuntimeController own = RuntimeController::from_json(file);
  EXPECT_EQ(plant::description_hash(own.controller().nominal_model().description()),
            file["plant_hash"].get<std::string>());
  const RuntimeController given = RuntimeController::from_json(file, model());
  EXPECT_EQ(own.params().values, given.params().values);

  plant::ModelDescription heavier = model().description();
  heavier.links[1].mass *= 1.1;
  const plant::Model other(heavier);
  try {
    RuntimeController::from_json(file, other);
    ADD_FAILURE() << "another plant was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_EQ(
        msg.rfind("/plant: the gains were tuned on plant " + file["plant_hash"].get<std::string>() +
                      ", the nominal model given is " + plant::description_hash(heavier) +
                      ": first difference at /plant/arm/links/1/mass (1.5 in the file, " +
                      json(heavier.links[1].mass).dump() + " given)",
                  0),
        0u)
        << msg;
  }
  // A difference of round-off size (here 7 ulp of a mass) is the same plant.
  plant::ModelDescription rounded = model().description();
  rounded.links[1].mass *= 1.0 + 1e-15;
  ASSERT_NE(plant::description_hash(rounded), file["plant_hash"].get<std::string>());
  EXPECT_NO_THROW(RuntimeController::from_json(file, plant::Model(rounded)));
  const RuntimeController allowed =
      RuntimeController::from_json(file, other, GainPrecision::kDouble, PlantCheck::kAllowOther);
  EXPECT_EQ(allowed.controller().nominal_model().description().links[1].mass,
            heavier.links[1].mass);

  json v2 = file;
  v2["schema_version"] = 2;
  v2.erase("plant");
  v2.erase("plant_hash");
  EXPECT_NO_THROW(RuntimeController::from_json(v2, other));  // nothing to check
  try {
    RuntimeController::from_json(v2);
    ADD_FAILURE() << "a file without a plant was loaded without a model";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/plant: missing", 0), 0u) << e.what();
  }
}

// The plant's JSON form is a fixed point (so its hash identifies it): parsing what
// description_to_json writes gives the same description, bit for bit, for the presets and a
// mount rotation that rpy angles do not round-trip (a quarter turn).
TEST(PlantHash, DescriptionJsonIsAFixedPoint) {
  for (const plant::ModelDescription& d :
       {plant::default_description(), plant::fixed_arm_description(),
        plant::base_only_description()}) {
    std::vector<plant::ModelIssue> issues;
    const plant::ModelDescription back =
        plant::description_from_json(plant::description_to_json(d), "/plant", &issues);
    ASSERT_TRUE(issues.empty()) << issues.front().path << ": " << issues.front().message;
    EXPECT_EQ(plant::description_to_json(back), plant::description_to_json(d));
    EXPECT_EQ(plant::description_hash(back), plant::description_hash(d));
    EXPECT_EQ(back.mount.matrix(), d.mount.matrix());
  }
  plant::ModelDescription d = plant::default_description();
  const std::string h = plant::description_hash(d);
  d.gravity = 9.80665;
  EXPECT_NE(plant::description_hash(d), h);
}

TEST(RuntimeController, FromFilePrefixesThePathAndRejectsMalformedJson) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("runtime_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto good = dir / "gains.json", broken = dir / "broken.json", wrong = dir / "wrong.json";
  std::ofstream(good) << gain_file().dump(2);
  std::ofstream(broken) << "{ not json";
  json w = gain_file();
  w["schema_version"] = 7;
  std::ofstream(wrong) << w.dump();
  EXPECT_NO_THROW(RuntimeController::from_file(good, model()));
  auto message = [&](const std::filesystem::path& p) {
    try {
      RuntimeController::from_file(p, model());
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message(broken).rfind(broken.string() + ": malformed JSON", 0), 0u);
  EXPECT_EQ(message(wrong).rfind(wrong.string() + ": /schema_version: expected 1 to 3, got 7", 0),
            0u);
  EXPECT_EQ(message(dir / "absent.json").rfind((dir / "absent.json").string() + ": cannot", 0), 0u);
  std::filesystem::remove_all(dir);
}

TEST(RuntimeController, StepAndResetCheckSizes) {
  RuntimeController rt = RuntimeController::from_json(gain_file(), model());
  Measurement x = Measurement::zeros(model());
  Reference r = Reference::zeros(model());
  x.eta.resize(3);
  EXPECT_THROW(rt.reset(x), std::invalid_argument);
  EXPECT_THROW(rt.step(x, r), std::invalid_argument);
  x = Measurement::zeros(model());
  x.q(0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(rt.reset(x), std::invalid_argument);
  x = Measurement::zeros(model());
  r.arm_q.resize(1);
  EXPECT_THROW(rt.step(x, r), std::invalid_argument);
}

}  // namespace
}  // namespace controllers
