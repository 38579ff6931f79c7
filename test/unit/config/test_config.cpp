// The strict reader: each bad input yields ONE line naming the offending key;
// a good file reads back to the numbers it spells.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "pmilc/config/reader.hpp"
#include "pmilc/config/scenario.hpp"

namespace fs = std::filesystem;
using pmilc::config::ConfigError;
using pmilc::config::Document;

namespace {

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("pmilc-config-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = temp_dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// Error message of loading a scenario file with this text, or "" if it loads.
std::string load_error(const std::string& text) {
  const fs::path p = write("case.toml", text);
  try {
    (void)pmilc::config::load_scenario(p.string());
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// A valid scenario (paper V.B numbers) to which each case appends or replaces one thing.
const std::string kGood = R"(
name = "good"
[plant]
model = "physical"
load_weight_N = 49.0
P0_Pa = 1.8e5
substeps = 8
[plant.friction]
m = 0.02
n = 2.0
sign = -1
[valve]
min_Pa = 0.0
max_Pa = 6.0e5
lag_s = 0.005
[sensor]
quantisation_m = 1e-5
seed = 42
[reference]
kind = "sine"
amplitude_m = 0.02
offset_m = 0.02
frequency_Hz = 1.0
phase_rad = -1.5707963267948966
[constraints]
ks1 = 0.05
ks2 = 0.18
kc1 = 0.04
[controller]
kind = "rcilc"
dt_s = 0.001
[controller.rcilc]
kb1 = 0.01
kb2 = 0.024
kappa1 = 3.0
kappa2 = 10.0
p = 1e6
q = 5e4
[controller.pd_ilc]
gamma = 6e6
upsilon = 2e6
[estimator]
kind = "finite-difference"
[[faults]]
kind = "sensor-spike"
trial = 3
start_s = 0.25
duration_s = 0.002
magnitude = 0.001
)";

// Replace the first occurrence of `from` in the good file by `to`.
std::string patched(const std::string& from, const std::string& to) {
  std::string s = kGood;
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << "test bug: '" << from << "' not in the good file";
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

struct BadCase {
  const char* what;
  std::string text;
  const char* key;  // the error must name this key (or token)
};

}  // namespace

TEST(ConfigGood, RoundTripsToTheNumbersInTheFile) {
  const fs::path p = write("good.toml", kGood);
  const auto s = pmilc::config::load_scenario(p.string());
  EXPECT_EQ(s.name, "good");
  EXPECT_EQ(s.plant.model, pmilc::config::PlantModel::physical);
  // 49 N / 9.81 m/s² is the mass; exact same double expression as the reader's.
  EXPECT_DOUBLE_EQ(s.plant.params.mass_kg, 49.0 / 9.81);
  EXPECT_EQ(s.plant.P0_Pa, 1.8e5);
  EXPECT_EQ(s.plant.substeps, 8);
  EXPECT_EQ(s.plant.friction_sign, -1.0);
  EXPECT_EQ(s.valve.lag_s, 0.005);
  EXPECT_EQ(s.sensor.quantisation_m, 1e-5);
  EXPECT_EQ(s.sensor.seed, 42u);
  EXPECT_EQ(s.reference.sine.frequency_Hz, 1.0);
  EXPECT_EQ(s.reference.T_s, 1.0);  // default T = 1/f
  EXPECT_EQ(s.constraints.kc1_m, 0.04);
  // kc2 defaults to max|x_r2| = A·2πf = 0.02·2π m/s; the 1 ms grid hits the peak (t = 0.25 s)
  // exactly, so only sin/cos round-off remains: 1e-12 m/s is ~1e4 ulps of 0.126.
  EXPECT_NEAR(s.constraints.kc2_mps, 0.02 * 2 * M_PI, 1e-12);
  EXPECT_EQ(s.controller.kind, pmilc::core::ControllerKind::rcilc_sampled);
  EXPECT_EQ(s.controller.dt_s, 0.001);
  EXPECT_EQ(s.controller.rcilc.p, 1e6);
  EXPECT_EQ(s.controller.rcilc.q, 5e4);
  EXPECT_EQ(s.controller.barrier.kb2_mps, 0.024);
  EXPECT_EQ(s.controller.pd_ilc.gamma_Pa_per_m, 6e6);
  EXPECT_EQ(s.estimator.kind, pmilc::config::EstimatorKind::finite_difference);
  ASSERT_EQ(s.faults.size(), 1u);
  EXPECT_EQ(s.faults[0].kind, pmilc::config::FaultKind::sensor_spike);
  EXPECT_EQ(s.faults[0].trial, 3);
  EXPECT_EQ(s.faults[0].magnitude, 0.001);
  EXPECT_EQ(s.ticks_per_trial(), 1000u);
}

// Issue 16: the barrier gains have one home, [controller.barrier]; kGood still spells them in
// [controller.rcilc] (their old place), which reads the same values with one notice line per key.
TEST(ConfigGood, BarrierKeysInTheOldPlaceReadWithANotice) {
  const pmilc::config::Scenario old = pmilc::config::load_scenario(write("old.toml", kGood).string());
  ASSERT_EQ(old.notices.size(), 3u);
  for (const char* k : {"kb1", "kb2", "kappa1"}) {
    const auto it = std::find_if(old.notices.begin(), old.notices.end(), [&](const std::string& n) {
      return n.find(std::string("controller.rcilc.") + k + " has moved to controller.barrier." + k) != std::string::npos;
    });
    ASSERT_NE(it, old.notices.end()) << k;
    EXPECT_EQ(it->find('\n'), std::string::npos) << *it;
  }
  std::string moved = kGood;
  for (const char* line : {"kb1 = 0.01\n", "kb2 = 0.024\n", "kappa1 = 3.0\n"}) moved.erase(moved.find(line), std::strlen(line));
  moved += "\n[controller.barrier]\nkb1 = 0.01\nkb2 = 0.024\nkappa1 = 3.0\n";
  const pmilc::config::Scenario now = pmilc::config::load_scenario(write("new.toml", moved).string());
  EXPECT_TRUE(now.notices.empty());
  EXPECT_EQ(now.controller.barrier.kb1_m, old.controller.barrier.kb1_m);
  EXPECT_EQ(now.controller.barrier.kb2_mps, old.controller.barrier.kb2_mps);
  EXPECT_EQ(now.controller.barrier.kappa1, old.controller.barrier.kappa1);
  // Both places at once: refused, naming the old key.
  const std::string both = load_error(kGood + "\n[controller.barrier]\nkb1 = 0.01\n");
  EXPECT_NE(both.find("controller.rcilc.kb1"), std::string::npos) << both;
  EXPECT_NE(both.find("controller.barrier.kb1"), std::string::npos) << both;
  // (15) refused in the new place names the new place.
  std::string bad15 = moved;
  bad15.replace(bad15.find("kb1 = 0.01\nkb2 = 0.024\nkappa1"), 10, "kb1 = 0.02");
  EXPECT_NE(load_error(bad15).find("controller.barrier.kb1"), std::string::npos) << load_error(bad15);
}

TEST(ConfigGood, DaemonSectionsAreLeftToTheDaemon) {
  const fs::path p = write("daemon.toml", kGood + "\n[supervisor]\nmargin_m = 0.001\n");
  EXPECT_NO_THROW((void)pmilc::config::load_scenario(p.string()));
}

TEST(ConfigReader, OtherSectionsUseTheSameReader) {
  const Document d = Document::parse("[telemetry]\nrate_Hz = 500\nurl = \"memq://\"\n", "t.toml");
  const auto t = d.root().table("telemetry");
  EXPECT_EQ(t.number("rate_Hz", 1000.0, pmilc::config::Range::positive(), "Hz"), 500.0);
  EXPECT_EQ(t.string("url", ""), "memq://");
  EXPECT_EQ(t.integer("decimation", 1, 1, 100), 1);  // absent → default
  EXPECT_NO_THROW(d.finish());
}

TEST(ConfigBad, EachErrorIsOneLineNamingTheKey) {
  const std::string huge = "# " + std::string(1100 * 1024, 'x') + "\n";
  const std::vector<BadCase> cases = {
      {"wrong type: string for a number", patched("P0_Pa = 1.8e5", "P0_Pa = \"180000\""), "plant.P0_Pa"},
      {"wrong type: float for an integer", patched("substeps = 8", "substeps = 8.5"), "plant.substeps"},
      {"wrong type: number for a string", patched("kind = \"rcilc\"", "kind = 3"), "controller.kind"},
      {"wrong type: bool for a table", kGood + "\n[controller.noilc]\nrho = true\n",
       "controller.noilc.rho"},
      {"out of range: P0 above the valve model", patched("P0_Pa = 1.8e5", "P0_Pa = 7e5"), "plant.P0_Pa"},
      {"out of range: substeps 0", patched("substeps = 8", "substeps = -1"), "plant.substeps"},
      {"out of range: dt 0", patched("dt_s = 0.001", "dt_s = 0.0"), "controller.dt_s"},
      {"valve max below min", patched("max_Pa = 6.0e5", "max_Pa = -1.0"), "valve.max_Pa"},
      {"P0 outside the valve range", patched("max_Pa = 6.0e5", "max_Pa = 1.0e5"), "plant.P0_Pa"},
      {"unknown key at the root", "speed = 3\n" + kGood, "speed"},
      {"unknown key in a section (typo)", patched("lag_s = 0.005", "lag_sec = 0.005"), "valve.lag_sec"},
      {"unknown key in a sub-table", patched("kb2 = 0.024", "kb_2 = 0.024"), "controller.rcilc.kb_2"},
      {"unknown key in an array of tables", kGood + "colour = \"red\"\n", "faults[0].colour"},
      {"unknown section", kGood + "\n[plotting]\ndpi = 100\n", "plotting"},
      {"duplicate key", patched("kappa2 = 10.0", "kappa2 = 10.0\nkappa2 = 11.0"), "kappa2"},
      {"empty file", "", "(file)"},
      {"only comments", "# nothing here\n\n", "(file)"},
      {"non-UTF-8", "name = \"caf\xe9\"\n", "UTF-8"},
      {"syntax error", "[plant\nP0_Pa = 1\n", "(syntax)"},
      {"N*dt != T", patched("dt_s = 0.001", "dt_s = 0.0003"), "controller.dt_s"},
      {"non-closed sine reference", kGood + "", "reference.T_s"},  // replaced below
      {"non-closed sampled reference",
       patched("kind = \"sine\"\namplitude_m = 0.02\noffset_m = 0.02\nfrequency_Hz = 1.0\nphase_rad = -1.5707963267948966",
               "kind = \"samples\"\nT_s = 1.0\npositions_m = [0.0, 0.01, 0.02, 0.01, 0.005]"),
       "reference.positions_m"},
      {"kb2 violating (15)", patched("kb2 = 0.024", "kb2 = 0.12"), "controller.rcilc.kb2"},
      {"kb1 violating (15)", patched("kb1 = 0.01", "kb1 = 0.02"), "controller.rcilc.kb1"},
      {"kc >= ks", patched("kc1 = 0.04", "kc1 = 0.05"), "constraints.kc1"},
      {"kc below the reference (Assumption 1)", patched("kc1 = 0.04", "kc1 = 0.03"), "constraints.kc1"},
      {"negative gain", patched("p = 1e6", "p = -1e6"), "controller.rcilc.p"},
      {"negative PD gain", patched("gamma = 6e6", "gamma = -6e6"), "controller.pd_ilc.gamma"},
      {"non-finite number", patched("q = 5e4", "q = nan"), "controller.rcilc.q"},
      {"infinite number", patched("q = 5e4", "q = inf"), "controller.rcilc.q"},
      {"bad choice", patched("model = \"physical\"", "model = \"quantum\""), "plant.model"},
      {"both load weight and mass", patched("load_weight_N = 49.0", "load_weight_N = 49.0\nload_mass_kg = 5.0"),
       "plant.load_mass_kg"},
      {"friction sign not +-1", patched("sign = -1", "sign = 0.5"), "plant.friction.sign"},
      {"section is not a table", "plant = 3\n", "plant"},
      {"unknown fault kind", patched("kind = \"sensor-spike\"", "kind = \"meteor\""), "faults[0].kind"},
      {"fault without duration", patched("duration_s = 0.002", ""), "faults[0].duration_s"},
      {"huge file", huge, "(file)"},
      {"negative seed", patched("seed = 42", "seed = -1"), "sensor.seed"},
      // The product law's own table ([controller.sampled], docs/control.md).
      {"sampled: negative grid step", kGood + "\n[controller.sampled]\nq_grid_ticks = -1\n",
       "controller.sampled.q_grid_ticks"},
      {"sampled: grid step of the wrong type", kGood + "\n[controller.sampled]\nq_grid_ticks = \"auto\"\n",
       "controller.sampled.q_grid_ticks"},
      {"sampled: negative switch guard", kGood + "\n[controller.sampled]\nswitch_guard_s = -0.05\n",
       "controller.sampled.switch_guard_s"},
      {"sampled: switch guard after below -1", kGood + "\n[controller.sampled]\nswitch_guard_after_s = -2\n",
       "controller.sampled.switch_guard_after_s"},
      {"sampled: negative command hold", kGood + "\n[controller.sampled]\nswitch_command_hold_s = -0.01\n",
       "controller.sampled.switch_command_hold_s"},
      {"sampled: gain margin of 1 (no margin)", kGood + "\n[controller.sampled]\ngain_margin = 1.0\n",
       "controller.sampled.gain_margin"},
      {"sampled: learning gain 2 (divergent)", kGood + "\n[controller.sampled]\nlearning_gain = 2.0\n",
       "controller.sampled.learning_gain"},
      // The trial-domain θ̂ ([controller.theta], issue 14).
      {"theta: unknown key", kGood + "\n[controller.theta]\nenable = true\n", "controller.theta.enable"},
      {"theta: box upside down", kGood + "\n[controller.theta]\nspring_scale_min = 1.2\nspring_scale_max = 1.1\n",
       "controller.theta.spring_scale_max"},
      {"theta: applied the next trial (no time for the fit)", kGood + "\n[controller.theta]\napply_delay_trials = 1\n",
       "controller.theta.apply_delay_trials"},
      {"theta: on for another law", patched("kind = \"rcilc\"", "kind = \"pd-ilc\"") + "\n[controller.theta]\nenabled = true\n",
       "controller.theta.enabled"},
  };
  EXPECT_GE(cases.size(), 40u) << "issue 7 asks for a table of at least 40 bad configs";
  int n = 0;
  for (BadCase c : cases) {
    if (std::string(c.what) == "non-closed sine reference")
      c.text = patched("frequency_Hz = 1.0", "frequency_Hz = 1.0\nT_s = 1.5");
    const std::string msg = load_error(c.text);
    SCOPED_TRACE(c.what);
    if (std::getenv("PMILC_TEST_VERBOSE")) std::fprintf(stderr, "%-40s %s\n", c.what, msg.c_str());
    ASSERT_FALSE(msg.empty()) << "accepted a bad input";
    EXPECT_EQ(msg.rfind("config error: ", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "more than one line: " << msg;
    EXPECT_NE(msg.find(c.key), std::string::npos) << "does not name " << c.key << ": " << msg;
    ++n;
  }
  EXPECT_GE(n, 25);
}

TEST(ConfigBad, FileSystemProblems) {
  const auto err = [](const std::string& path) {
    try {
      (void)pmilc::config::load_scenario(path);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string missing = err((temp_dir() / "does-not-exist.toml").string());
  EXPECT_NE(missing.find("(missing)"), std::string::npos) << missing;
  const std::string dir = err(temp_dir().string());
  EXPECT_NE(dir.find("a directory"), std::string::npos) << dir;
}

TEST(ConfigBad, DuplicateKeyNamesLineAndColumn) {
  const std::string msg = load_error("[valve]\nmin_Pa = 0\nmin_Pa = 1\n");
  // toml++ points at the second definition: line 3.
  EXPECT_NE(msg.find(":3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("min_Pa"), std::string::npos) << msg;
}
