#include "core/blocks.hpp"

#include <cstdio>

#include "core/pyfloat.hpp"

namespace core {

void check_state(const double* x, int n, double t, const double* previous) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(x[i]))
            throw SimulationError("state x[" + std::to_string(i) + "] = " + py_repr(x[i]) + " is not finite at t = " +
                                  py_g(t, 17) + " s");
    const bool crossed = previous && std::cos(x[kTheta]) * std::cos(previous[kTheta]) <= 0.0;
    if (crossed || std::fabs(std::cos(x[kTheta])) < kSingularityCos)
        throw SimulationError("pitch theta = " + py_repr(x[kTheta]) + " rad at t = " + py_g(t, 17) +
                              " s is at the Euler-angle singularity (|cos theta| < 1e-6 or crossed): the body-rate "
                              "map of Eq. 2 is not invertible");
}

void check_stage(const double* x, int n, double t, int stage) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += x[i];
    if (!(std::isfinite(sum) && std::fabs(std::cos(x[kTheta])) >= kSingularityCos)) {
        try {
            check_state(x, n, t, nullptr);
        } catch (const SimulationError& exc) {
            throw SimulationError("RK4 stage " + std::to_string(stage) + ": " + exc.what());
        }
    }
}

void check_resolved(const double* previous, const double* x, int n, const std::vector<int>& angles, double t,
                    double h) {
    int worst = -1;
    double jump = 0.0;
    for (int i : angles) {  // numpy.argmax: the first largest
        const double j = std::fabs(x[i] - previous[i]);
        if (worst < 0 || j > jump) {
            worst = i;
            jump = j;
        }
    }
    if (worst >= 0 && jump > kMaxAngleStep)
        throw SimulationError("coordinate q[" + std::to_string(worst) + "] moved " + py_g(jump, 6) +
                              " rad in one internal step of " + py_g(h, 6) + " s at t = " + py_g(t, 17) + " s (rate " +
                              py_g(x[n / 2 + worst], 6) + " /s): the motion is not resolved (limit 0.1 rad per step; "
                              "reduce max_step, or the attitude is near the Euler singularity theta = +-pi/2)");
}

void PlantCore::rhs(const double* x, const double* u, double* dx) {
    for (int i = 0; i < nq; ++i) dx[i] = x[nq + i];
    generalized_force(x, u, force.data(), nq);
    dyn.forward_dynamics(x, x + nq, force.data(), dx + nq);
}

// integrator.rk4_step, in the same operation order
void PlantCore::rk4_step(double t, std::vector<double>& x, const double* u, double h) {
    const int n = 2 * nq;
    const double half = 0.5 * h;
    rhs(x.data(), u, k1.data());
    for (int i = 0; i < n; ++i) stage[i] = x[i] + half * k1[i];
    check_stage(stage.data(), n, t + half, 2);
    rhs(stage.data(), u, k2.data());
    for (int i = 0; i < n; ++i) stage[i] = x[i] + half * k2[i];
    check_stage(stage.data(), n, t + half, 3);
    rhs(stage.data(), u, k3.data());
    for (int i = 0; i < n; ++i) stage[i] = x[i] + h * k3[i];
    check_stage(stage.data(), n, t + h, 4);
    rhs(stage.data(), u, k4.data());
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

void PlantCore::integrate(double t, std::vector<double>& x, const double* u, double step, double max_step) {
    double count = std::ceil(step / max_step - 1e-9);  // integrator.substeps
    if (count < 1) count = 1;
    if (!(count <= kMaxSubsteps)) {
        char digits[400];
        std::snprintf(digits, sizeof digits, "%.0f", count);
        throw SimulationError("step " + py_repr(step) + " s with max_step " + py_repr(max_step) + " s needs " + digits +
                              " internal steps (at most 1000000 per call)");
    }
    const long n = static_cast<long>(count);
    const double h = step / static_cast<double>(n);
    const int size = 2 * nq;
    for (long k = 0; k < n; ++k) {
        previous = x;
        rk4_step(t + static_cast<double>(k) * h, x, u, h);
        const double at = t + static_cast<double>(k + 1) * h;
        check_state(x.data(), size, at, previous.data());
        check_resolved(previous.data(), x.data(), size, angles, at, h);
    }
}

void ControllerLaw::output(const double* q, const double* qd, const double* q_des, const double* qd_des,
                           const double* qdd_des, const double* e_int, double* u, double* s, const double* v) {
    for (int i = 0; i < nq; ++i) {
        e[i] = q_des[i] - q[i];
        e_dot[i] = qd_des[i] - qd[i];
    }
    for (int i = 0; i < nq; ++i) s[i] = e_dot[i] + gains.kp[i] * e[i] + gains.ki[i] * e_int[i];
    for (int i = 0; i < nq; ++i) {
        double f;  // control.switching_term
        switch (mode) {
            case Mode::SMC: f = np_sign(s[i]); break;
            case Mode::BLSMC: {
                f = s[i] / reaching.boundary_layer;  // numpy.clip(s / phi, -1, 1)
                if (f < -1.0) f = -1.0;
                else if (f > 1.0) f = 1.0;
                break;
            }
            case Mode::NFSMC: f = nonlinear(s[i]); break;
            case Mode::STSMC:
                f = reaching.st_lambda * std::sqrt(std::fabs(s[i])) * np_sign(s[i]);
                if (v) f = f + v[i];
                break;
            default: f = fuzzy(s[i]);  // FSMC, FREE
        }
        qdd_cmd[i] = qdd_des[i] + gains.kp[i] * e_dot[i] + gains.ki[i] * e[i] + gains.ks[i] * s[i] + gains.g[i] * f;
    }
    if (mode == Mode::FREE)
        dyn.free_floating_force(q, qd, qdd_cmd.data(), force.data());
    else
        dyn.inverse_dynamics(q, qd, qdd_cmd.data(), force.data());
    actuation(q, force.data(), u, nq);
}

}  // namespace core
