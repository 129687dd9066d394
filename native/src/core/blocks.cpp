#include "core/blocks.hpp"

#include "core/pyfloat.hpp"

namespace core {

std::string singularity_message(double theta, double t, const char* where) {
    return "pitch theta = " + py_repr(theta) + " rad at t = " + py_g(t, 17) + " s" + where +
           " is at the Euler-angle singularity (|cos theta| < 1e-6 or crossed): the body-rate map of Eq. 2 is "
           "not invertible";
}

void check_state(const std::vector<double>& x, double t, const std::vector<double>* previous) {
    for (size_t i = 0; i < x.size(); ++i)
        if (!std::isfinite(x[i]))
            throw SimulationError("state x[" + std::to_string(i) + "] = " + py_repr(x[i]) + " is not finite at t = " +
                                  py_g(t, 17) + " s");
    const bool crossed = previous && std::cos(x[4]) * std::cos((*previous)[4]) <= 0.0;
    if (crossed || std::fabs(std::cos(x[4])) < kSingularityCos) throw SimulationError(singularity_message(x[4], t));
}

void PlantCore::rhs(const double* x, const double* u, double* dx, double theta0, double t) {
    const double c = std::cos(x[4]);
    if (std::isfinite(x[4]) && (std::fabs(c) < kSingularityCos || c * std::cos(theta0) <= 0.0))
        throw SimulationError(singularity_message(x[4], t, " (an RK4 stage)"));
    for (int i = 0; i < nq; ++i) dx[i] = x[nq + i];
    generalized_force(x, u, force.data(), nq);
    dyn.forward_dynamics(x, x + nq, force.data(), dx + nq);
}

// integrator.rk4_step, in the same operation order
void PlantCore::rk4_step(double t, std::vector<double>& x, const double* u, double h) {
    const int n = 2 * nq;
    const double half = 0.5 * h, theta0 = x[4];
    rhs(x.data(), u, k1.data(), theta0, t);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + half * k1[i];
    rhs(stage.data(), u, k2.data(), theta0, t + half);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + half * k2[i];
    rhs(stage.data(), u, k3.data(), theta0, t + half);
    for (int i = 0; i < n; ++i) stage[i] = x[i] + h * k3[i];
    rhs(stage.data(), u, k4.data(), theta0, t + h);
    const double sixth = h / 6.0;
    for (int i = 0; i < n; ++i) {
        double k = k2[i];
        k += k3[i];
        k *= 2.0;
        k += k1[i];
        k += k4[i];
        k *= sixth;
        x[i] = x[i] + k;
    }
}

long PlantCore::substeps(double step, double max_step) {
    const double n = std::ceil(step / max_step - 1e-9);
    if (!(n <= kMaxSubsteps))
        throw SimulationError("communicationStepSize = " + py_repr(step) + " s needs " + py_g(n, 6) +
                              " RK4 substeps of at most max_step = " + py_repr(max_step) +
                              " s; more than 1000000 in one doStep are refused (bound on the work of a step)");
    return n < 1 ? 1 : static_cast<long>(n);
}

void PlantCore::integrate(double t, std::vector<double>& x, const double* u, double step, double max_step) {
    const long n = substeps(step, max_step);
    const double h = step / static_cast<double>(n);
    for (long k = 0; k < n; ++k) rk4_step(t + static_cast<double>(k) * h, x, u, h);
}

void ControllerLaw::output(const double* q, const double* qd, const double* q_des, const double* qd_des,
                           const double* qdd_des, const double* e_int, double* u, double* s) {
    for (int i = 0; i < nq; ++i) {
        e[i] = q_des[i] - q[i];
        e_dot[i] = qd_des[i] - qd[i];
    }
    for (int i = 0; i < nq; ++i) s[i] = e_dot[i] + gains.kp[i] * e[i] + gains.ki[i] * e_int[i];
    for (int i = 0; i < nq; ++i) {
        const double f = smc ? np_sign(s[i]) : fuzzy(s[i]);
        qdd_cmd[i] = qdd_des[i] + gains.kp[i] * e_dot[i] + gains.ki[i] * e[i] + gains.ks[i] * s[i] + gains.g[i] * f;
    }
    dyn.inverse_dynamics(q, qd, qdd_cmd.data(), force.data());
    actuation(q, force.data(), u, nq);
}

}  // namespace core
