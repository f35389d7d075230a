// A second implementation of a slipsweep plane sweep, written the way the SLIP model is
// usually coded with Boost.Odeint: a std::array<double, 4> stance state (x', y, vx, vy in the
// foot frame), the system as a function object, boost::numeric::odeint::runge_kutta4 with the
// fixed step dt, liftoff and ground contact found by bisection on the step length, flight in
// closed form, one cell per OpenMP iteration. It shares no code with slipsweep: the model and
// the classification rules are coded again from docs/model.md.
//
//   odeint_sweep SWEEP.json [--threads N] [--compare RESULT.h5 [--min-agreement F]]
//
// SWEEP.json: a plane of two linspace axes, "k" x "gamma_td_deg" (the shipped passive sweeps),
// "energy" and "apex_height" for the start apex; c and tau are honoured. Prints the wall time,
// RK4 steps and steps/s, and with --compare the share of cells whose outcome, reason and period
// match those of slipsweep's RESULT.h5 of the same sweep; exit code 1 if the share of matching
// outcomes is below F (the test of tests/CMakeLists.txt).

#include <hdf5.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <boost/numeric/odeint.hpp>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using State = std::array<double, 4>;  // x' = x - x_foot, y, vx, vy
namespace ode = boost::numeric::odeint;

struct Params {
  double m, l0, g, k, c, tau, gamma_td;
};

/// Stance: axial spring-damper force F = k (l0 - l) - c l', hip torque tau.
struct Stance {
  const Params& p;
  void operator()(const State& s, State& ds, double /*t*/) const {
    const double x = s[0], y = s[1], vx = s[2], vy = s[3];
    const double l = std::sqrt(x * x + y * y);
    const double ldot = (x * vx + y * vy) / l;
    const double f = p.k * (p.l0 - l) - p.c * ldot;
    ds[0] = vx;
    ds[1] = vy;
    ds[2] = (f * x / l + p.tau * y / (l * l)) / p.m;
    ds[3] = (f * y / l - p.tau * x / (l * l)) / p.m - p.g;
  }
  /// Vertical ground reaction force.
  double grf_y(const State& s) const {
    const double x = s[0], y = s[1];
    const double l = std::sqrt(x * x + y * y);
    const double f = p.k * (p.l0 - l) - p.c * (x * s[2] + y * s[3]) / l;
    return f * y / l - p.tau * x / (l * l);
  }
};

// Outcome and reason names, as in the flag_meanings of slipsweep's files.
enum Reason { periodic, flight_ground, stance_ground, backward, budget, unbounded, stance_timeout, no_start, converging };
const char* const kReasonName[] = {"periodic", "flight_ground", "stance_ground",  "backward",  "budget",
                                   "unbounded", "stance_timeout", "no_start", "converging"};
const char* outcome_of(Reason r) {
  switch (r) {
    case periodic:
    case converging: return "periodic";
    case flight_ground:
    case stance_ground:
    case backward: return "fall";
    case no_start: return "invalid";
    default: return "diverging";
  }
}

struct Classify {
  int max_strides = 100, max_period = 8;
  double periodic_tol = 1e-9, cycle_tol = 1e-6, converge_tol = 1e-3, max_apex_height = 10;
};
struct Integrator {
  double dt = 1e-4, event_tol = 1e-12, stance_timeout_periods = 10;
};

struct Cell {
  Reason reason = budget;
  int period = 0;
  std::uint64_t steps = 0;
};

using Apex = std::array<double, 2>;  // (y / l0, vx / sqrt(g l0))
double dist(const Apex& a, const Apex& b) { return std::max(std::fabs(a[0] - b[0]), std::fabs(a[1] - b[1])); }

/// Period test at apex n (the last of `z`): smallest p with two matching lags, reduced to the
/// minimal period of the cycle; 0 if none.
int period_of(const std::vector<Apex>& z, const Classify& cl) {
  const int n = static_cast<int>(z.size()) - 1;
  for (int p = 1; p <= cl.max_period && 2 * p <= n; ++p) {
    if (dist(z[n], z[n - p]) > cl.periodic_tol || dist(z[n - p], z[n - 2 * p]) > cl.periodic_tol) continue;
    for (int d = 1; d < p; ++d) {
      if (p % d) continue;
      bool cycle = true;
      for (int i = 0; i < p && cycle; ++i) cycle = dist(z[n - i], z[n - i - d]) <= cl.cycle_tol;
      if (cycle) return d;
    }
    return p;
  }
  return 0;
}

/// Converging test at apex n = max_strides: the period p of a steady geometric approach, 0 if none.
int converging_period(const std::vector<Apex>& z, const Classify& cl) {
  const int n = static_cast<int>(z.size()) - 1;
  for (int p = 1; p <= cl.max_period && n >= 3 * p; ++p) {
    bool ok = true;
    for (int c = 0; c < 2 && ok; ++c) {
      const double d0 = z[n][c] - z[n - p][c], d1 = z[n - p][c] - z[n - 2 * p][c], d2 = z[n - 2 * p][c] - z[n - 3 * p][c];
      if (std::fabs(d0) <= cl.periodic_tol) continue;
      const double lam = d0 / d1, lam1 = d1 / d2;
      ok = std::fabs(lam) < 1 && std::fabs(lam - lam1) <= 0.1 * (1 - std::fabs(lam)) &&
           std::fabs(d0 * lam / (1 - lam)) <= cl.converge_tol;
    }
    if (ok) return p;
  }
  return 0;
}

/// One run from the start apex (y0, E).
Cell run_cell(const Params& p, double energy, double y0, const Integrator& in, const Classify& cl) {
  Cell cell;
  const double v2 = 2 * (energy / p.m - p.g * y0);
  if (v2 < 0) return {no_start, 0, 0};
  const double y_td = p.l0 * std::cos(p.gamma_td), vscale = std::sqrt(p.g * p.l0);
  const auto timeout = static_cast<std::uint64_t>(
      std::ceil(in.stance_timeout_periods * 3.14159265358979323846 * std::sqrt(p.m / p.k) / in.dt));
  const Stance stance{p};
  ode::runge_kutta4<State> rk4;
  std::vector<Apex> z{{y0 / p.l0, std::sqrt(v2) / vscale}};
  double y = y0, vx = std::sqrt(v2);
  for (int n = 0;; ++n) {
    if (y <= y_td) return {flight_ground, 0, cell.steps};
    if (vx <= 0) return {backward, 0, cell.steps};
    // Flight to touchdown (closed form), then stance.
    State s{-p.l0 * std::sin(p.gamma_td), y_td, vx, -std::sqrt(2 * p.g * (y - y_td))};
    bool loaded = stance.grf_y(s) > 0;
    const auto event = [&](const State& x, bool is_loaded) { return x[1] <= 0 || (is_loaded && stance.grf_y(x) <= 0); };
    std::uint64_t stance_steps = 0;
    for (;;) {
      const State start = s;
      rk4.do_step(stance, s, 0.0, in.dt);
      ++cell.steps, ++stance_steps;
      if (!std::isfinite(s[0] + s[1] + s[2] + s[3])) return {unbounded, 0, cell.steps};
      if (event(s, loaded)) {
        // Bisect the step length: the event is false at lo, true at hi.
        double lo = 0, hi = in.dt;
        State at_hi = s;
        while (hi - lo > in.event_tol) {
          const double mid = 0.5 * (lo + hi);
          State trial = start;
          rk4.do_step(stance, trial, 0.0, mid);
          ++cell.steps;
          if (event(trial, loaded)) hi = mid, at_hi = trial;
          else lo = mid;
        }
        s = at_hi;
        break;
      }
      loaded = loaded || stance.grf_y(s) > 0;
      if (stance_steps >= timeout) return {stance_timeout, 0, cell.steps};
    }
    if (s[1] <= 0) return {stance_ground, 0, cell.steps};
    // Liftoff: the next apex is the vertex of the flight parabola.
    y = s[1] + s[3] * s[3] / (2 * p.g);
    vx = s[2];
    z.push_back({y / p.l0, vx / vscale});
    if (!std::isfinite(y) || !std::isfinite(vx) || y > cl.max_apex_height * p.l0) return {unbounded, 0, cell.steps};
    if (y <= y_td) return {flight_ground, 0, cell.steps};
    if (vx <= 0) return {backward, 0, cell.steps};
    if (const int per = period_of(z, cl)) return {periodic, per, cell.steps};
    if (n + 1 == cl.max_strides) {
      if (const int per = converging_period(z, cl)) return {converging, per, cell.steps};
      return {budget, 0, cell.steps};
    }
  }
}

std::vector<double> linspace(const nlohmann::json& a) {
  const double lo = a.at(0), hi = a.at(1);
  const int n = a.at(2);
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = n == 1 ? lo : lo + (hi - lo) * i / (n - 1);
  return v;
}

/// A uint8 dataset of a result file and the words of its flag_meanings.
std::vector<std::uint8_t> read_flags(hid_t f, const char* name, std::vector<std::string>& words) {
  const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
  const hid_t space = H5Dget_space(ds);
  std::vector<std::uint8_t> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Dread(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  const hid_t attr = H5Aopen(ds, "flag_meanings", H5P_DEFAULT);
  const hid_t type = H5Aget_type(attr);
  std::string text;
  if (H5Tis_variable_str(type) > 0) {
    char* s = nullptr;
    H5Aread(attr, type, &s);
    text = s;
    H5free_memory(s);
  } else {
    text.resize(H5Tget_size(type));
    H5Aread(attr, type, text.data());
  }
  std::istringstream in(text.c_str());
  for (std::string w; in >> w;) words.push_back(w);
  H5Tclose(type), H5Aclose(attr), H5Sclose(space), H5Dclose(ds);
  return v;
}

}  // namespace

int run(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]).rfind("-", 0) == 0) {
    std::fprintf(stderr, "usage: odeint_sweep SWEEP.json [--threads N] [--compare RESULT.h5 [--min-agreement F]]\n");
    return 2;
  }
  int threads = omp_get_max_threads();
  std::string compare;
  double min_agreement = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) == "--threads") threads = std::stoi(argv[i + 1]);
    else if (std::string(argv[i]) == "--compare") compare = argv[i + 1];
    else if (std::string(argv[i]) == "--min-agreement") min_agreement = std::stod(argv[i + 1]);
  }
  std::ifstream file(argv[1]);
  if (!file) throw std::runtime_error(std::string(argv[1]) + ": cannot read");
  const nlohmann::json sweep = nlohmann::json::parse(file);
  const nlohmann::json& model = sweep.at("model");
  Params base{model.at("m"), model.at("l0"), model.at("g"), 0, model.value("c", 0.0), model.value("tau", 0.0), 0};
  const double energy = model.at("energy"), y0 = model.at("apex_height");
  Integrator in;
  Classify cl;
  if (sweep.contains("integrator")) {
    const auto& j = sweep["integrator"];
    in.dt = j.value("dt", in.dt), in.event_tol = j.value("event_tol", in.event_tol);
    in.stance_timeout_periods = j.value("stance_timeout_periods", in.stance_timeout_periods);
  }
  if (sweep.contains("classify")) {
    const auto& j = sweep["classify"];
    cl.max_strides = j.value("max_strides", cl.max_strides), cl.max_period = j.value("max_period", cl.max_period);
    cl.periodic_tol = j.value("periodic_tol", cl.periodic_tol), cl.cycle_tol = j.value("cycle_tol", cl.cycle_tol);
    cl.converge_tol = j.value("converge_tol", cl.converge_tol);
    cl.max_apex_height = j.value("max_apex_height", cl.max_apex_height);
  }
  const auto& axes = sweep.at("axes");
  if (axes.size() != 2 || axes[0].at("param") != "k" || axes[1].at("param") != "gamma_td_deg") {
    std::fprintf(stderr, "odeint_sweep: only k x gamma_td_deg planes\n");
    return 2;
  }
  const std::vector<double> ks = linspace(axes[0].at("linspace")), gammas = linspace(axes[1].at("linspace"));
  const std::size_t cells = ks.size() * gammas.size();
  std::vector<Cell> out(cells);

  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for num_threads(threads) schedule(dynamic, 16)
  for (std::size_t i = 0; i < cells; ++i) {
    Params p = base;
    p.k = ks[i / gammas.size()];
    p.gamma_td = gammas[i % gammas.size()] * 3.14159265358979323846 / 180;
    out[i] = run_cell(p, energy, y0, in, cl);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::uint64_t steps = 0;
  for (const Cell& c : out) steps += c.steps;
  std::printf("odeint_sweep: %zu cells on %d threads in %.3f s: %.4g RK4 steps, %.4g RK4 steps/s\n", cells, threads,
              wall, double(steps), double(steps) / wall);

  if (!compare.empty()) {
    const hid_t f = H5Fopen(compare.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) {
      std::fprintf(stderr, "odeint_sweep: cannot open %s\n", compare.c_str());
      return 1;
    }
    std::vector<std::string> outcome_words, reason_words, unused;
    const std::vector<std::uint8_t> outcome = read_flags(f, "outcome", outcome_words);
    const std::vector<std::uint8_t> reason = read_flags(f, "reason", reason_words);
    std::vector<std::uint8_t> period(cells);
    std::vector<std::uint64_t> steps_of(cells);
    hid_t ds = H5Dopen2(f, "period", H5P_DEFAULT);
    H5Dread(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, period.data());
    H5Dclose(ds);
    ds = H5Dopen2(f, "steps", H5P_DEFAULT);
    H5Dread(ds, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, steps_of.data());
    H5Dclose(ds);
    H5Fclose(f);
    if (outcome.size() != cells) {
      std::fprintf(stderr, "odeint_sweep: %s has %zu cells, the sweep %zu\n", compare.c_str(), outcome.size(), cells);
      return 1;
    }
    std::size_t same_outcome = 0, same_all = 0, same_steps = 0;
    for (std::size_t i = 0; i < cells; ++i) {
      const bool o = outcome_words.at(outcome[i]) == outcome_of(out[i].reason);
      const bool r = reason_words.at(reason[i]) == kReasonName[out[i].reason];
      const int per = out[i].reason == periodic || out[i].reason == converging ? out[i].period : 0;
      const bool pe = (per == 0 && period[i] == 0) || per == period[i];
      same_outcome += o;
      same_all += o && r && pe;
      same_steps += steps_of[i] == out[i].steps;
    }
    std::printf("agreement with %s: outcome %zu of %zu cells (%.4f); outcome, reason and period %zu (%.4f); "
                "RK4 step count %zu (%.4f)\n",
                compare.c_str(), same_outcome, cells, double(same_outcome) / double(cells), same_all,
                double(same_all) / double(cells), same_steps, double(same_steps) / double(cells));
    if (double(same_outcome) < min_agreement * double(cells)) return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {  // bad JSON, a missing key, an unreadable file
    std::fprintf(stderr, "odeint_sweep: %s\n", e.what());
    return 2;
  }
}
