#include "fit_plot.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "pmilc/core/model_fit_sim.hpp"
#include "pmilc/core/model_fit_valve.hpp"

namespace pmilc::identify_app {

namespace {

struct Series {
  std::vector<double> x, y;
  const char* colour;
  bool dots;
  const char* label;
};

// One panel at (ox, oy) of size w × h: axes with their ranges, the series, a title.
void panel(std::ostringstream& svg, double ox, double oy, double w, double h, const std::vector<Series>& ss,
           const char* title, const char* xlabel, const char* ylabel) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Series& s : ss)
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
        x0 = std::min(x0, s.x[i]); x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]); y1 = std::max(y1, s.y[i]);
      }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;
  auto X = [&](double v) { return ox + 50 + (v - x0) / (x1 - x0) * (w - 60); };
  auto Y = [&](double v) { return oy + h - 30 - (v - y0) / (y1 - y0) * (h - 50); };
  svg << "<rect x='" << ox + 50 << "' y='" << oy + 20 << "' width='" << w - 60 << "' height='" << h - 50
      << "' fill='none' stroke='#888'/>\n";
  svg << "<text x='" << ox + 50 << "' y='" << oy + 14 << "' font-size='13'>" << title << "</text>\n";
  char b[160];
  std::snprintf(b, sizeof b, "%s: %.3g … %.3g", xlabel, x0, x1);
  svg << "<text x='" << ox + 50 << "' y='" << oy + h - 10 << "' font-size='11'>" << b << "</text>\n";
  std::snprintf(b, sizeof b, "%s: %.3g … %.3g", ylabel, y0, y1);
  svg << "<text x='" << ox + w - 10 << "' y='" << oy + 14 << "' font-size='11' text-anchor='end'>" << b << "</text>\n";
  double ly = oy + 34;
  for (const Series& s : ss) {
    if (s.dots) {
      for (std::size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          svg << "<circle cx='" << X(s.x[i]) << "' cy='" << Y(s.y[i]) << "' r='1.2' fill='" << s.colour << "'/>\n";
    } else {
      svg << "<polyline fill='none' stroke-width='1.2' stroke='" << s.colour << "' points='";
      for (std::size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) svg << X(s.x[i]) << ',' << Y(s.y[i]) << ' ';
      svg << "'/>\n";
    }
    svg << "<text x='" << ox + 60 << "' y='" << ly << "' font-size='11' fill='" << s.colour << "'>" << s.label << "</text>\n";
    ly += 14;
  }
}

}  // namespace

std::string write_fit_figure(const std::string& path, const IdentificationLog& log, const core::ModelFitResult& r) {
  const core::ModelFitData d = fit_data(log);
  const double dt = d.dt_s, x0 = r.x0_m.value, lag = r.lag_s.value;
  std::vector<double> P;
  std::vector<core::DampingBranch> br;
  core::applied_pressures(d.command_Pa, dt, d.valve, lag, d.initial_pressure_Pa, P, br);
  const std::size_t n = P.size();
  const auto delay = static_cast<std::size_t>(std::max(0, d.measurement_delay_ticks));
  // The model open loop from the first valid sample at rest; x_m[k] is the state of tick k − delay.
  std::size_t k0 = 0;
  while (k0 < n && !d.valid[k0]) ++k0;
  if (k0 + delay + 2 >= n) return "no valid samples";
  std::vector<double> xs(n - k0 + 1, NAN);
  core::simulate_model(r.params, x0, d.friction, P, br, k0, n - k0 - delay, dt, d.x_m[k0 + delay], 0.0, xs);
  // Static map: measured (x, applied P) every 20th valid tick, the model's equilibrium (2) over the range.
  Series meas{{}, {}, "#1f77b4", true, "measured x at the applied pressure (every 20th tick)"};
  double Plo = 1e300, Phi = -1e300;
  for (std::size_t k = k0; k + delay < n; k += 20)
    if (d.valid[k + delay]) {
      meas.x.push_back(1e-5 * P[k]);
      meas.y.push_back(1e3 * d.x_m[k + delay]);
      Plo = std::min(Plo, P[k]);
      Phi = std::max(Phi, P[k]);
    }
  Series eq{{}, {}, "#d62728", false, "identified model, equilibrium (2): (F(P) − Mg)/K(P) − x0"};
  for (int i = 0; i <= 200; ++i) {
    const double p = Plo + (Phi - Plo) * i / 200.0;
    eq.x.push_back(1e-5 * p);
    eq.y.push_back(1e3 * (std::max(0.0, r.params.equilibrium_contraction(p)) - x0));
  }
  // Dynamics: the whole run (every 40th tick) and a 4 s zoom at 65 % of it.
  auto timeline = [&](std::size_t a, std::size_t b, std::size_t step, Series& m, Series& s) {
    for (std::size_t k = a; k < b && k + delay < n; k += step) {
      const double t = static_cast<double>(k) * dt;
      m.x.push_back(t);
      m.y.push_back(d.valid[k + delay] ? 1e3 * d.x_m[k + delay] : NAN);
      s.x.push_back(t);
      s.y.push_back(1e3 * xs[k - k0]);
    }
  };
  Series m1{{}, {}, "#1f77b4", false, "measured x"}, s1{{}, {}, "#d62728", false, "identified model, open loop"};
  timeline(k0, n, 40, m1, s1);
  const std::size_t za = k0 + static_cast<std::size_t>(0.65 * static_cast<double>(n - k0));
  const std::size_t zb = std::min(n, za + static_cast<std::size_t>(4.0 / dt));
  Series m2 = m1, s2 = s1;
  m2.x.clear(); m2.y.clear(); s2.x.clear(); s2.y.clear();
  timeline(za, zb, 2, m2, s2);
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='1000' height='760' font-family='sans-serif'>\n"
      << "<rect width='1000' height='760' fill='white'/>\n";
  panel(svg, 0, 0, 500, 380, {meas, eq}, "static map", "applied P [bar]", "x [mm]");
  panel(svg, 500, 0, 500, 380, {m2, s2}, "dynamics, 4 s zoom", "t [s]", "x [mm]");
  panel(svg, 0, 380, 1000, 380, {m1, s1}, "dynamics, the whole experiment", "t [s]", "x [mm]");
  svg << "</svg>\n";
  std::ofstream f(path);
  f << svg.str();
  return f ? "" : "cannot write " + path;
}

}  // namespace pmilc::identify_app
