// [model] (issue 15): the controller's model apart from [plant] (the sim's truth). A [model] that
// spells [plant]'s values runs bit-identically to no [model]; another [model] moves the law and
// leaves the simulated muscle alone; every bad [model] is one line naming its key.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/study/feasibility.hpp"
#include "pmilc/study/runner.hpp"

namespace fs = std::filesystem;
using pmilc::config::Scenario;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

const std::string kRig = read_text(std::string(PMILC_CONFIGS_DIR) + "/rig-realistic.toml");

// (44) with the 49 N load, friction and τ̂ = valve.lag_s of rig-realistic: what [plant] means there.
const std::string kModel44 = R"(
[model]
force = [0.0024, -146.8]
spring_low = [-0.205, 39542.0]
spring_high = [0.025, 1819.6]
spring_switch_Pa = 1.75528e5
damping_inflation = [-1.52e-4, 2829.76]
damping_deflation = [-1.25e-3, 3068.4]
load_weight_N = 49.0
valve_lag_s = 0.01
[model.friction]
m = 0.02
n = 2.0
)";

Scenario load(const std::string& text) {
  static int n = 0;
  const fs::path d = fs::temp_directory_path() / ("pmilc-model-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::string name = std::to_string(n++);  // (not "m" + …: GCC 12's -Wrestrict false positive)
  name += ".toml";
  const fs::path p = d / name;
  std::ofstream(p) << text;
  return pmilc::config::load_scenario(p.string());
}

std::string load_error(const std::string& text) {
  try {
    (void)load(text);
  } catch (const pmilc::config::ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string replaced(const std::string& s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  if (at == std::string::npos) {
    ADD_FAILURE() << "no '" << from << "' to replace";
    return s;
  }
  return s.substr(0, at) + to + s.substr(at + from.size());
}

std::vector<pmilc::study::TrialMetrics> run3(const Scenario& s) {
  pmilc::study::StudyOptions o;
  o.iterations = 3;
  return pmilc::study::run_study(s, o).trials;
}

}  // namespace

TEST(ModelSection, WithoutModelTheControllerBelievesThePlant) {
  const Scenario s = load(kRig);
  EXPECT_FALSE(s.has_model);
  EXPECT_NE(s.model_notice.find("no [model] section"), std::string::npos) << s.model_notice;
  EXPECT_EQ(s.model_notice.find('\n'), std::string::npos);
  const pmilc::config::ModelSection m = s.controller_model();
  EXPECT_EQ(m.params.force.slope, s.plant.params.force.slope);
  EXPECT_EQ(m.params.mass_kg, s.plant.params.mass_kg);
  EXPECT_EQ(m.P0_Pa, s.plant.P0_Pa);
  EXPECT_EQ(m.valve_lag_s, s.valve.lag_s);  // τ̂ < 0 (absent) = valve.lag_s, as before issue 15
  // The old key sets τ̂, with one notice naming the new place.
  const Scenario old = load(replaced(kRig, "[controller.sampled]", "[controller.sampled]\nmodel_valve_lag_s = 0.007"));
  EXPECT_EQ(old.controller_model().valve_lag_s, 0.007);
  ASSERT_EQ(old.notices.size(), 1u);
  EXPECT_NE(old.notices[0].find("has moved to model.valve_lag_s"), std::string::npos) << old.notices[0];
}

// The bit-identity a config without [model] relies on: [model] = [plant]'s values → byte-identical JSON.
TEST(ModelSection, ModelEqualToThePlantRunsBitIdentically) {
  const Scenario plain = load(kRig), with = load(kRig + kModel44);
  ASSERT_TRUE(with.has_model);
  EXPECT_TRUE(with.model_notice.empty());
  EXPECT_EQ(pmilc::study::to_json(plain, run3(plain), true), pmilc::study::to_json(plain, run3(with), true));
}

// Another [model] moves the law (its inverse, gains) but not the simulated muscle: trial 1's command
// differs while the sim's truth (plant) is untouched; the feasibility check reads [model].
TEST(ModelSection, AnotherModelMovesTheLawNotTheSim) {
  const Scenario plain = load(kRig);
  const Scenario stiff = load(kRig + replaced(replaced(kModel44, "[-0.205, 39542.0]", "[-0.2255, 43496.2]"),
                                              "[0.025, 1819.6]", "[0.0275, 2001.56]"));  // K ×1.1
  EXPECT_EQ(stiff.plant.params.spring_low.offset, plain.plant.params.spring_low.offset);
  EXPECT_EQ(stiff.controller_model().params.spring_low.offset, 43496.2);
  const auto a = run3(plain), b = run3(stiff);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_NE(a[0].max_abs_u, b[0].max_abs_u);
  // A stiffer model needs more pressure for the same reach: the check reads it (x0 moves by ≈ 1/1.1).
  const double x0a = pmilc::study::assess(plain).x0_m, x0b = pmilc::study::assess(stiff).x0_m;
  EXPECT_NEAR(x0b / x0a, 1.0 / 1.1, 1e-9);
}

TEST(ModelSection, EachBadModelIsOneLineNamingTheKey) {
  struct Case {
    const char* what;
    std::string text;
    const char* key;
  };
  const std::string m = kModel44;
  const std::vector<Case> cases = {
      {"missing force", replaced(m, "force = [0.0024, -146.8]\n", ""), "model.force"},
      {"missing lag", replaced(m, "valve_lag_s = 0.01\n", ""), "model.valve_lag_s"},
      {"missing load", replaced(m, "load_weight_N = 49.0\n", ""), "model.load_mass_kg"},
      {"three numbers", replaced(m, "[0.0024, -146.8]", "[0.0024, -146.8, 1.0]"), "model.force"},
      {"one number", replaced(m, "[0.0024, -146.8]", "[0.0024]"), "model.force"},
      {"force falling with P", replaced(m, "[0.0024, -146.8]", "[-0.0024, 1146.8]"), "model.force"},
      {"negative K on the high branch", replaced(m, "[0.025, 1819.6]", "[0.025, -19819.6]"), "model.spring_high"},
      {"K <= 0 on the low branch", replaced(m, "[-0.205, 39542.0]", "[-0.205, 9542.0]"), "model.spring_low"},
      {"negative B", replaced(m, "[-1.25e-3, 3068.4]", "[-1.25e-2, 3068.4]"), "model.damping_deflation"},
      {"switch outside the valve", replaced(m, "1.75528e5", "7e5"), "model.spring_switch_Pa"},
      {"lag in ms", replaced(m, "valve_lag_s = 0.01", "valve_lag_s = 10.5"), "model.valve_lag_s"},
      {"both load keys", replaced(m, "load_weight_N = 49.0", "load_weight_N = 49.0\nload_mass_kg = 5.0"),
       "model.load_mass_kg"},
      {"unknown key", replaced(m, "valve_lag_s = 0.01", "valve_lag_s = 0.01\nlag_ms = 10"), "model.lag_ms"},
      {"string for numbers", replaced(m, "[0.0024, -146.8]", "\"0.0024\""), "model.force"},
      {"P0 against plant.P0", replaced(m, "valve_lag_s = 0.01", "valve_lag_s = 0.01\nP0_Pa = 2e5"), "model.P0_Pa"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string msg = load_error(kRig + c.text);
    if (std::getenv("PMILC_TEST_VERBOSE")) std::fprintf(stderr, "%-32s %s\n", c.what, msg.c_str());
    ASSERT_FALSE(msg.empty()) << "accepted";
    EXPECT_EQ(msg.rfind("config error: ", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
  }
  // τ̂ in two places: refused, naming the old one.
  const std::string both = load_error(replaced(kRig, "[controller.sampled]", "[controller.sampled]\nmodel_valve_lag_s = 0.01") + m);
  EXPECT_NE(both.find("controller.sampled.model_valve_lag_s"), std::string::npos) << both;
}
