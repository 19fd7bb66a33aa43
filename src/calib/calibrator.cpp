#include "dem/calib/calibrator.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>

#include "dem/core/error.hpp"

namespace dem::calib {

std::vector<double> ParamSpace::to_u(const std::vector<double>& x) const {
  std::vector<double> u(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double xi = std::clamp(x[i], p[i].lo, p[i].hi);
    u[i] = p[i].log ? std::log(xi / p[i].lo) / std::log(p[i].hi / p[i].lo) : (xi - p[i].lo) / (p[i].hi - p[i].lo);
  }
  return u;
}

std::vector<double> ParamSpace::to_x(const std::vector<double>& u) const {
  std::vector<double> x(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double ui = std::clamp(u[i], 0.0, 1.0);
    x[i] = p[i].log ? p[i].lo * std::pow(p[i].hi / p[i].lo, ui) : p[i].lo + ui * (p[i].hi - p[i].lo);
  }
  return x;
}

namespace {
/// Normalised distance below which two points are the same point (rescaling round-off, ~1e-16).
constexpr double kSamePointU = 1e-12;
struct Ctx {
  const std::function<double(const std::vector<double>&)>* f;
  const ParamSpace* s;
  OptResult* r;
  int maxeval;
  std::exception_ptr error;  ///< an exception of the objective, re-thrown after NLopt returns
  std::vector<std::pair<std::vector<double>, double>> seen;  ///< (u, J) of every evaluated point
  std::vector<double> best_u;  ///< u of the best point (where a restart begins)
};
double trampoline(const std::vector<double>& u, std::vector<double>&, void* d) {
  Ctx& c = *static_cast<Ctx*>(d);
  // NLopt asks for the start first, which was already evaluated (trampoline_start): a repeat is
  // answered from memory and does not spend the evaluation budget. "Repeat" within kSamePointU:
  // with per-coordinate initial steps NLopt rescales the coordinates, and the round trip brings
  // the start back up to an ulp away (a new DEM run with its own chaotic scatter).
  const auto near = [](double a, double b) { return std::fabs(a - b) <= kSamePointU; };
  for (const auto& [us, Js] : c.seen)
    if (std::equal(u.begin(), u.end(), us.begin(), near)) return std::isfinite(Js) ? Js : 1e30;
  const std::vector<double> x = c.s->to_x(u);
  double J = 0;
  try {
    J = (*c.f)(x);
  } catch (...) {
    c.error = std::current_exception();
    throw nlopt::forced_stop();
  }
  c.seen.emplace_back(u, J);
  c.r->trace_x.push_back(x);
  c.r->trace_J.push_back(J);
  if (c.r->evals == 0 || J < c.r->J) {
    c.r->J = J;
    c.r->x = x;
    c.best_u = u;
  }
  ++c.r->evals;
  if (c.r->evals >= c.maxeval) throw nlopt::forced_stop();
  return std::isfinite(J) ? J : 1e30;
}
/// Evaluate the start point exactly (outside NLopt), recorded like any other evaluation: at x0
/// itself, not at to_x(to_u(x0)), which can differ in the last bits (log-scale moduli). A DEM run
/// at a point one ulp away is a new simulation with its own chaotic scatter (the KFS loop: the
/// confirmed point J 0.5501 came back as 0.5536, and the "recalibration" ended worse than it began).
void trampoline_start(const std::vector<double>& x0, const std::vector<double>& u, Ctx& c) {
  const std::vector<double>& x = x0;
  const double J = (*c.f)(x);
  c.seen.emplace_back(u, J);
  c.r->trace_x.push_back(x);
  c.r->trace_J.push_back(J);
  c.r->J = J;
  c.r->x = x;
  c.best_u = u;
  ++c.r->evals;
}
}  // namespace

std::vector<double> initial_steps(const std::vector<double>& u, double rho_begin) {
  std::vector<double> dx(u.size(), rho_begin);
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double d = std::min(u[i], 1.0 - u[i]);  // distance to the nearer bound
    if (d > 0.0 && d < rho_begin) dx[i] = std::max(d, kMinInitialStepShare * rho_begin);
  }
  return dx;
}

OptResult minimize_bobyqa(const std::function<double(const std::vector<double>&)>& f, const ParamSpace& space,
                          const std::vector<double>& x0, int maxeval, double rho_begin, double rho_end,
                          bool restart) {
  OptResult r;
  const std::size_t n = space.size();
  if (n == 0) {
    r.x = {};
    r.J = f({});
    r.evals = 1;
    r.trace_x.push_back({});
    r.trace_J.push_back(r.J);
    r.status = "no free parameters";
    return r;
  }
  std::vector<double> u = space.to_u(x0);
  // The start itself is evaluated first and competes for the best point: NLopt's BOBYQA can still
  // move a start very close to a bound (initial_steps' floor) before its first evaluation, and a
  // recalibration must never end worse than the point it started from.
  Ctx c{&f, &space, &r, maxeval, nullptr, {}, {}};
  {
    trampoline_start(x0, u, c);
    if (r.evals >= maxeval) {
      r.status = "evaluation budget used (" + std::to_string(maxeval) + ")";
      return r;
    }
  }
  const double rb = std::min(rho_begin, 0.49);
  const int fresh = static_cast<int>(2 * n + 1);  // evaluations a new quadratic model needs (the best is memoised)
  for (;;) {
    nlopt::opt o(nlopt::LN_BOBYQA, static_cast<unsigned>(n));
    o.set_lower_bounds(std::vector<double>(n, 0.0));
    o.set_upper_bounds(std::vector<double>(n, 1.0));
    o.set_min_objective(trampoline, &c);
    // Steps shortened near a bound (initial_steps: with one step for all, a confirming refit from
    // stiffening s = 0.19 in [0, 10] was built around s = 1; docs/calibration.md, eighth run).
    // NLopt rescales the coordinates so that the steps are equal; the tolerance is scaled with
    // them so that rho_end / rho_begin is unchanged.
    const std::vector<double> dx = initial_steps(u, rb);
    std::vector<double> xtol(n);
    for (std::size_t i = 0; i < n; ++i) xtol[i] = rho_end * dx[i] / rb;
    o.set_initial_step(dx);
    o.set_xtol_abs(xtol);
    o.set_maxeval(maxeval + 1);  // our own counter stops it first (forced_stop) so the last point counts
    double fval = 0;
    bool converged = false;
    const double J_before = r.J;
    try {
      const nlopt::result res = o.optimize(u, fval);
      converged = res == nlopt::XTOL_REACHED || res == nlopt::SUCCESS;
      r.status = res == nlopt::XTOL_REACHED ? "converged (trust radius reached rho_end)" : "stopped (code " + std::to_string(static_cast<int>(res)) + ")";
    } catch (const nlopt::forced_stop&) {
      r.status = "evaluation budget used (" + std::to_string(maxeval) + ")";
    } catch (const nlopt::roundoff_limited&) {
      r.status = "stopped: roundoff limited";
    } catch (const Error&) {
      throw;  // a library error inside the objective (bad input) is not an optimiser outcome
    } catch (const std::exception& e) {
      r.status = std::string("stopped: ") + e.what();
    }
    if (c.error) std::rethrow_exception(c.error);
    // a restart only after a run that converged, improved on where it began (a run that found
    // nothing better would only repeat itself around the same point) and left room for a new model
    if (!restart || !converged || maxeval - r.evals < fresh || !(r.J < J_before)) break;
    u = c.best_u;
    ++r.restarts;
  }
  if (r.restarts > 0) r.status += " after " + std::to_string(r.restarts) + " restart(s)";
  if (r.evals == 0) throw Error("BOBYQA made no evaluation (" + r.status + ")");
  return r;
}

}  // namespace dem::calib
