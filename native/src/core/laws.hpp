// The blocks' equations, ported from the Python core one function at a time, in the same
// floating-point order (so the native FMUs give the twins' bits; see docs/fmus.md):
//   attitude  spacerobot/attitude.py      (E^T tau_body and its inverse)
//   fuzzy     spacerobot/fuzzy.py         (FuzzyMap, numpy.linspace / numpy.interp semantics)
//   control   spacerobot/control.py       (Gains, sliding surface, switching term)
//   quintic   spacerobot/trajectory.py    (normalised rest-to-rest quintic)
//   disturbance spacerobot/disturbance.py (gain A sin(omega t + phase))
// Arrays are paper order: q = [x, y, z, phi, theta, psi, th1..thn], n + 6 = nq.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/pyfloat.hpp"
#include "core/robot.hpp"

namespace core {

// ---- attitude ------------------------------------------------------------------------------
// Generalized force E^T tau_body on (phi, theta, psi) of a body-frame torque.
inline void generalized_from_body_torque(double phi, double theta, const double* tau, double* out) {
    const double sf = std::sin(phi), cf = std::cos(phi), st = std::sin(theta), ct = std::cos(theta);
    const double tx = tau[0], ty = tau[1], tz = tau[2];
    out[0] = tx;
    out[1] = cf * ty - sf * tz;
    out[2] = -st * tx + sf * ct * ty + cf * ct * tz;
}

// Body torque tau_body = E^-T Q whose generalized force on the Euler coordinates is Q.
inline void body_torque_from_generalized(double phi, double theta, const double* q, double* out) {
    const double sf = std::sin(phi), cf = std::cos(phi), tt = std::tan(theta), ct = std::cos(theta);
    const double qf = q[0], qt = q[1], qp = q[2];
    out[0] = qf;
    out[1] = sf * tt * qf + cf * qt + sf / ct * qp;
    out[2] = cf * tt * qf - sf * qt + cf / ct * qp;
}

// Q of the physical actuation u (dynamics.generalized_force), in place allowed.
inline void generalized_force(const double* q, const double* u, double* out, int nq) {
    double t[3];
    generalized_from_body_torque(q[3], q[4], u + 3, t);
    for (int i = 0; i < nq; ++i) out[i] = u[i];
    for (int i = 0; i < 3; ++i) out[3 + i] = t[i];
}

// u whose generalized force is Q (dynamics.actuation).
inline void actuation(const double* q, const double* force, double* out, int nq) {
    double t[3];
    body_torque_from_generalized(q[3], q[4], force + 3, t);
    for (int i = 0; i < nq; ++i) out[i] = force[i];
    for (int i = 0; i < 3; ++i) out[3 + i] = t[i];
}

// ---- fuzzy map -----------------------------------------------------------------------------
// numpy.linspace(start, stop, num): y = arange(num) * step + start, last = stop.
inline std::vector<double> linspace(double start, double stop, int num) {
    std::vector<double> y(num);
    const int div = num - 1;
    const double delta = stop - start;
    const double step = delta / div;
    for (int i = 0; i < num; ++i) y[i] = (step == 0 ? static_cast<double>(i) / div * delta : static_cast<double>(i) * step) + start;
    if (num > 1) y[num - 1] = stop;
    return y;
}

struct FuzzyMap {
    double input_range = 5.0, width = 5.0 / 3.0, output_range = 5.0;
    int n_sets = 7;
    std::vector<double> centres, singletons, slopes;
    std::vector<double> given_singletons;  // explicit output singletons (NFSMC), else evenly spaced
    bool is_partition = true;

    double spacing() const { return 2.0 * input_range / (n_sets - 1); }

    // FuzzyMap.validate + __post_init__; throws ParameterError.
    void configure() {
        const char* names[] = {"input_range", "width", "output_range"};
        const double values[] = {input_range, width, output_range};
        for (int i = 0; i < 3; ++i)
            if (!std::isfinite(values[i]) || values[i] <= 0)
                throw ParameterError(std::string("fuzzy ") + names[i] + " = " + py_repr(values[i]) +
                                     ": must be a finite number > 0");
        if (width <= spacing() / 2.0)
            throw ParameterError("fuzzy width = " + py_repr(width) + ": must exceed half the set spacing (" +
                                 py_g(spacing() / 2, 6) + "), or some inputs fire no rule");
        centres = linspace(-input_range, input_range, n_sets);
        singletons = given_singletons.empty() ? linspace(-output_range, output_range, n_sets) : given_singletons;
        is_partition = std::fabs(width - spacing()) <= 1e-12 * spacing();
        // numpy.interp precomputes the slopes when len(xp) <= len(x) (always here: 6 + n >= 7),
        // as dy / dx (a division: a product with 1 / dx differs by a rounding unit for the
        // nonlinear map's singletons; the paper's slopes are exactly 1 either way)
        slopes.assign(n_sets - 1, 0.0);
        for (int i = 0; i < n_sets - 1; ++i)
            slopes[i] = (singletons[i + 1] - singletons[i]) / (centres[i + 1] - centres[i]);
    }

    // numpy.interp(s, centres, singletons) of one value (compiled_base.c arr_interp).
    double interp(double x) const {
        const int n = n_sets;
        if (std::isnan(x)) return x;
        if (x < centres[0]) return singletons[0];
        if (x > centres[n - 1]) return singletons[n - 1];
        int j = 0;  // largest j with centres[j] <= x
        while (j + 1 < n && centres[j + 1] <= x) ++j;
        if (j == n - 1) return singletons[j];
        if (centres[j] == x) return singletons[j];
        double r = slopes[j] * (x - centres[j]) + singletons[j];
        if (std::isnan(r)) {
            r = slopes[j] * (x - centres[j + 1]) + singletons[j + 1];
            if (std::isnan(r) && singletons[j] == singletons[j + 1]) r = singletons[j];
        }
        return r;
    }

    // The general zero-order Sugeno output sum(mu_k c_k) / sum(mu_k) (weighted_average).
    double weighted_average(double s) const {
        double num = 0.0, den = 0.0;
        for (int k = 0; k < n_sets; ++k) {
            double mu = std::fabs(s - centres[k]);
            mu *= -1.0 / width;
            mu += 1.0;
            if (mu < 0.0) mu = 0.0;  // numpy.clip(mu, 0, 1)
            else if (mu > 1.0) mu = 1.0;
            if (k == 0 && s <= centres[0]) mu = 1.0;
            if (k == n_sets - 1 && s >= centres[n_sets - 1]) mu = 1.0;
            num += mu * singletons[k];
            den += mu;
        }
        return num / den;
    }

    double operator()(double s) const { return is_partition ? interp(s) : weighted_average(s); }
};

// ---- control law ---------------------------------------------------------------------------
inline double np_sign(double s) {
    if (std::isnan(s)) return s;
    return s > 0 ? 1.0 : (s < 0 ? -1.0 : 0.0);
}

// ---- trajectory ----------------------------------------------------------------------------
// quintic(t, q0, qf, t0, tf) for one coordinate; the shape factors are shared by all.
struct QuinticShape {
    double shape, dshape, ddshape;
};

inline QuinticShape quintic_shape(double t, double t0, double tf) {
    const double span = tf - t0;
    double tau = (t - t0) / span;
    tau = 0.0 > tau ? 0.0 : tau;  // Python max(x, 0.0) keeps x unless 0.0 is larger
    tau = 1.0 < tau ? 1.0 : tau;  // min(x, 1.0)
    QuinticShape out;
    out.shape = py_pow(tau, 3) * (10.0 + tau * (-15.0 + 6.0 * tau));
    const bool moving = 0.0 < tau && tau < 1.0;
    out.dshape = moving ? 30.0 * py_pow(tau, 2) * py_pow(1.0 - tau, 2) / span : 0.0;
    out.ddshape = moving ? 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / py_pow(span, 2) : 0.0;
    return out;
}

}  // namespace core
