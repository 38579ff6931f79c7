#include "sweep.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <thread>

#include "pmilc/core/model_inverse.hpp"
#include "pmilc/study/runner.hpp"

namespace pmilc::sweep {

namespace {

// splitmix64 → [0, 1): the same interior points on every machine and compiler.
struct SplitMix {
  std::uint64_t s;
  double uniform() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
};

std::string fmt(const char* f, double v) {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// TV over one trial of the exact input of the model the controller believes ([model], or [plant]'s
// values without it), P_k − P0 along the reference [Pa].
double exact_tv(const config::Scenario& s) {
  const config::ModelSection m = s.controller_model();
  const std::vector<double> P = core::invert_along_reference(m.params, m.P0_Pa, s.sampled_reference()).P_Pa;
  double tv = 0.0;
  for (std::size_t k = 1; k < P.size(); ++k) tv += std::abs(P[k] - P[k - 1]);
  return tv;
}

SweepRow run_one(const config::Scenario& base, double tv_exact, const SweepRun& r, const SweepOptions& o) {
  SweepRow row;
  row.run = r;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    config::Scenario s = perturbed(base, r);
    s.controller.kind = o.kind;
    study::StudyOptions so;
    so.iterations = o.trials;
    const study::StudyResult res = study::run_study(s, so);
    for (const study::TrialMetrics& m : res.trials) {
      row.violations += m.constraint_violations;
      if (m.iteration >= 2) row.breaches_from_2 += m.barrier_breaches;
      row.max_z1_m.push_back(m.max_abs_z1);
      if (m.iteration >= 20) row.worst_from_20_m = std::max(row.worst_from_20_m, m.max_abs_z1);
      row.non_finite = row.non_finite || m.non_finite;
    }
    row.tv_ratio = res.trials.empty() || !(tv_exact > 0.0) ? 0.0 : res.trials.back().tv_u / tv_exact;
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return row;
}

}  // namespace

std::string_view to_string(PointKind k) noexcept {
  switch (k) {
    case PointKind::nominal: return "nominal";
    case PointKind::edge: return "edge";
    case PointKind::corner: return "corner";
    case PointKind::random: return "random";
  }
  return "?";
}

std::vector<PlantPoint> box_points(const Box& b, const PointSet& which, double model_lag_s, double nominal_noise_m) {
  std::vector<PlantPoint> out;
  PlantPoint nom;
  nom.label = "nominal";
  nom.lag_s = model_lag_s;
  nom.noise_m = nominal_noise_m;
  if (which.nominal) out.push_back(nom);
  struct Axis {
    const char* name;
    double lo, hi;
    double PlantPoint::*field;
  };
  const Axis axes[5] = {{"F", b.force_lo, b.force_hi, &PlantPoint::force},
                        {"K", b.spring_lo, b.spring_hi, &PlantPoint::spring},
                        {"B", b.damping_lo, b.damping_hi, &PlantPoint::damping},
                        {"lag", b.lag_lo_s, b.lag_hi_s, &PlantPoint::lag_s},
                        {"noise", b.noise_lo_m, b.noise_hi_m, &PlantPoint::noise_m}};
  if (which.edges)
    for (const Axis& a : axes)
      for (int hi = 0; hi < 2; ++hi) {
        PlantPoint p = nom;
        p.kind = PointKind::edge;
        p.*a.field = hi ? a.hi : a.lo;
        if (p.*a.field == nom.*a.field) continue;  // an edge that is the nominal plant (noise 0.02 mm)
        p.label = std::string(a.name) + (hi ? "+" : "-");
        out.push_back(p);
      }
  if (which.corners)
    for (int m = 0; m < 32; ++m) {
      PlantPoint p = nom;
      p.kind = PointKind::corner;
      p.label.clear();
      for (int i = 0; i < 5; ++i) {
        const bool hi = (m >> i) & 1;
        p.*axes[i].field = hi ? axes[i].hi : axes[i].lo;
        p.label += std::string(axes[i].name) + (hi ? "+" : "-");
      }
      out.push_back(p);
    }
  SplitMix rng{which.seed};
  for (int j = 0; j < which.n_random; ++j) {
    PlantPoint p = nom;
    p.kind = PointKind::random;
    char name[24];
    std::snprintf(name, sizeof name, "r%d", j + 1);
    p.label = name;
    for (const Axis& a : axes) p.*a.field = a.lo + (a.hi - a.lo) * rng.uniform();
    out.push_back(p);
  }
  return out;
}

config::Scenario perturbed(const config::Scenario& base, const SweepRun& r) {
  config::Scenario s = base;
  auto& g = s.controller.sampled;
  if (g.model_valve_lag_s < 0.0) g.model_valve_lag_s = base.valve.lag_s;  // the model keeps its lag
  s.plant.force_scale = base.plant.force_scale * r.plant.force;
  s.plant.spring_scale = base.plant.spring_scale * r.plant.spring;
  s.plant.damping_scale = base.plant.damping_scale * r.plant.damping;
  s.valve.lag_s = r.plant.lag_s;
  s.sensor.noise_std_m = r.plant.noise_m;
  s.sensor.seed = r.noise_seed;
  return s;
}

double SweepRow::z1_at(int trial) const {
  return trial >= 1 && static_cast<std::size_t>(trial) <= max_z1_m.size() ? max_z1_m[static_cast<std::size_t>(trial - 1)]
                                                                          : std::numeric_limits<double>::quiet_NaN();
}

std::vector<SweepRow> run_sweep(const std::vector<config::Scenario>& scenarios, const std::vector<SweepRun>& runs,
                                const SweepOptions& o) {
  std::vector<double> tv(scenarios.size());
  for (std::size_t i = 0; i < scenarios.size(); ++i) tv[i] = exact_tv(scenarios[i]);
  auto base_of = [&](const std::string& name) -> std::size_t {
    for (std::size_t i = 0; i < scenarios.size(); ++i)
      if (scenarios[i].name == name) return i;
    return scenarios.size();
  };
  std::vector<SweepRow> rows(runs.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t j; (j = next.fetch_add(1)) < runs.size();) {
      const std::size_t b = base_of(runs[j].scenario);
      if (b == scenarios.size()) {
        rows[j].run = runs[j];
        rows[j].error = "no scenario named " + runs[j].scenario;
        continue;
      }
      rows[j] = run_one(scenarios[b], tv[b], runs[j], o);
    }
  };
  const int n = std::max(1, std::min<int>(o.threads, static_cast<int>(runs.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return rows;
}

std::vector<std::string> goal_misses(const SweepRow& r) {
  std::vector<std::string> m;
  if (!r.error.empty()) return {"error: " + r.error};
  if (r.non_finite) m.push_back("non-finite");
  if (r.violations != 0) m.push_back(std::to_string(r.violations) + " violations");
  if (r.breaches_from_2 != 0) m.push_back(std::to_string(r.breaches_from_2) + " breaches from trial 2");
  for (std::size_t t = 10; t <= r.max_z1_m.size(); ++t)
    if (r.max_z1_m[t - 1] > 0.5e-3) {
      m.push_back("max|z1| " + fmt("%.3f", r.max_z1_m[t - 1] * 1e3) + " mm > 0.5 at trial " + std::to_string(t));
      break;
    }
  const double lim = r.run.plant.kind == PointKind::edge     ? 0.15e-3
                     : r.run.plant.kind == PointKind::corner ? 0.3e-3
                     : r.run.plant.kind == PointKind::nominal ? 0.05e-3
                                                              : std::numeric_limits<double>::infinity();
  if (r.max_z1_m.size() >= 20 && r.worst_from_20_m > lim)
    m.push_back("worst trials 20+ " + fmt("%.3f", r.worst_from_20_m * 1e3) + " mm > " + fmt("%.2f", lim * 1e3));
  if (r.run.plant.kind == PointKind::nominal && r.tv_ratio > 2.5) m.push_back("TV ratio " + fmt("%.2f", r.tv_ratio) + " > 2.5");
  return m;
}

std::string to_csv(const std::vector<SweepRow>& rows) {
  std::string out =
      "scenario,kind,label,force,spring,damping,lag_s,noise_m,seed,violations,breaches_from_2,z1_t1_m,z1_t5_m,z1_t10_m,"
      "z1_t20_m,worst_20_m,z1_last_m,tv_ratio,wall_s,goals,error\n";
  for (const SweepRow& r : rows) {
    const PlantPoint& p = r.run.plant;
    const std::vector<std::string> miss = goal_misses(r);
    char b[512];
    std::snprintf(b, sizeof b, "%s,%s,%s,%.6g,%.6g,%.6g,%.6g,%.6g,%llu,%lld,%lld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.4g,%.3f,%s,",
                  r.run.scenario.c_str(), std::string(to_string(p.kind)).c_str(), p.label.c_str(), p.force, p.spring,
                  p.damping, p.lag_s, p.noise_m, static_cast<unsigned long long>(r.run.noise_seed),
                  static_cast<long long>(r.violations), static_cast<long long>(r.breaches_from_2), r.z1_at(1), r.z1_at(5),
                  r.z1_at(10), r.z1_at(20), r.worst_from_20_m, r.max_z1_m.empty() ? 0.0 : r.max_z1_m.back(), r.tv_ratio,
                  r.wall_s, miss.empty() ? "ok" : "MISS");
    out += b;
    std::string e = r.error;
    std::replace(e.begin(), e.end(), ',', ';');
    out += e + "\n";
  }
  return out;
}

std::string to_json(const std::vector<SweepRow>& rows, const SweepOptions& o, double wall_s) {
  auto num = [](double v) { return std::isfinite(v) ? fmt("%.17g", v) : std::string("null"); };
  auto str = [](const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') q += '\\';
      q += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
    }
    return q + "\"";
  };
  std::string out = "{\n  \"trials\": " + std::to_string(o.trials) + ",\n  \"threads\": " + std::to_string(o.threads) +
                    ",\n  \"controller\": " + str(std::string(core::to_string(o.kind))) + ",\n  \"wall_time_s\": " +
                    num(wall_s) + ",\n  \"plants\": [\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const SweepRow& r = rows[i];
    const PlantPoint& p = r.run.plant;
    out += "    {\"scenario\": " + str(r.run.scenario) + ", \"kind\": " + str(std::string(to_string(p.kind))) +
           ", \"label\": " + str(p.label) + ", \"force_scale\": " + num(p.force) + ", \"spring_scale\": " + num(p.spring) +
           ", \"damping_scale\": " + num(p.damping) + ", \"valve_lag_s\": " + num(p.lag_s) +
           ", \"noise_std_m\": " + num(p.noise_m) + ", \"noise_seed\": " + std::to_string(r.run.noise_seed) +
           ", \"violations\": " + std::to_string(r.violations) + ", \"breaches_from_2\": " +
           std::to_string(r.breaches_from_2) + ", \"worst_from_20_m\": " + num(r.worst_from_20_m) +
           ", \"tv_ratio\": " + num(r.tv_ratio) + ", \"wall_s\": " + num(r.wall_s) + ", \"max_abs_z1_m\": [";
    for (std::size_t t = 0; t < r.max_z1_m.size(); ++t) out += (t ? ", " : "") + num(r.max_z1_m[t]);
    out += "], \"goal_misses\": [";
    const std::vector<std::string> miss = goal_misses(r);
    for (std::size_t t = 0; t < miss.size(); ++t) out += (t ? ", " : "") + str(miss[t]);
    out += "]}" + std::string(i + 1 < rows.size() ? ",\n" : "\n");
  }
  return out + "  ]\n}\n";
}

}  // namespace pmilc::sweep
