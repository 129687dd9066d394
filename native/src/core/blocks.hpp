// The blocks' cores without FMI: what the FMUs wrap and the compiled floor (native/floor) runs.
//   PlantCore       spacerobot/integrator.py: RK4 with equal substeps, the state checks
//   ControllerLaw   spacerobot/control.py: SlidingModeController.output, integrate_error
//   quintic         spacerobot/trajectory.py
//   disturbance     spacerobot/disturbance.py
#pragma once

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/dynamics.hpp"
#include "core/laws.hpp"

namespace core {

// The state left the domain where the model is valid (non-finite, Euler singularity).
class SimulationError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

constexpr double kSingularityCos = 1e-6;  // integrator.SINGULARITY_COS
constexpr double kMaxSubsteps = 1e6;     // refuse a doStep that needs more RK4 substeps than this

std::string singularity_message(double theta, double t, const char* where = "");

// integrator.check_state: finite, not at (or, since `previous`, across) theta = +-pi/2.
void check_state(const std::vector<double>& x, double t, const std::vector<double>* previous);

class PlantCore {
public:
    explicit PlantCore(const RobotDescription& robot) : dyn(robot), nq(dyn.nq()) {
        for (auto* v : {&k1, &k2, &k3, &k4, &stage, &force}) v->resize(2 * nq);
    }
    Dynamics dyn;
    const int nq;

    // dx/dt = [qd, qdd] under the physical actuation u (integrator.plant_rhs), after checking
    // the stage state against the singularity (theta0: pitch at the start of the substep).
    void rhs(const double* x, const double* u, double* dx, double theta0, double t);
    void rk4_step(double t, std::vector<double>& x, const double* u, double h);
    static long substeps(double step, double max_step);  // throws SimulationError above the limit
    // integrator.integrate over one communication step, in place
    void integrate(double t, std::vector<double>& x, const double* u, double step, double max_step);

private:
    std::vector<double> k1, k2, k3, k4, stage, force;
};

struct Gains {
    std::vector<double> kp, ki, ks, g;
};

class ControllerLaw {
public:
    ControllerLaw(const RobotDescription& model, Gains gains, bool smc, FuzzyMap fuzzy)
        : dyn(model), gains(std::move(gains)), smc(smc), fuzzy(std::move(fuzzy)), nq(dyn.nq()) {
        for (auto* v : {&e, &e_dot, &qdd_cmd, &force}) v->resize(nq);
    }
    Dynamics dyn;
    Gains gains;
    bool smc;
    FuzzyMap fuzzy;
    const int nq;
    // (u, s) = SlidingModeController.output(q, qd, q_des, qd_des, qdd_des, e_int)
    void output(const double* q, const double* qd, const double* q_des, const double* qd_des,
                const double* qdd_des, const double* e_int, double* u, double* s);

private:
    std::vector<double> e, e_dot, qdd_cmd, force;
};

// control.integrate_error: e_int + h (q_des - q)
inline void integrate_error(double* e_int, const double* q_des, const double* q, double h, int nq) {
    for (int i = 0; i < nq; ++i) {
        const double e = q_des[i] - q[i];
        e_int[i] = e_int[i] + h * e;
    }
}

// trajectory.quintic for all coordinates
inline void quintic(double t, const double* q0, const double* qf, double t0, double tf, int nq, double* q,
                    double* qd, double* qdd) {
    const QuinticShape s = quintic_shape(t, t0, tf);
    for (int i = 0; i < nq; ++i) {
        const double delta = qf[i] - q0[i];
        q[i] = q0[i] + delta * s.shape;
        qd[i] = delta * s.dshape;
        qdd[i] = delta * s.ddshape;
    }
}

// DisturbanceProfile.__call__
inline void disturbance(double t, bool enabled, double gain, const double* amplitude, const double* omega,
                        const double* phase, int n, double* d) {
    for (int i = 0; i < n; ++i) d[i] = enabled ? gain * amplitude[i] * std::sin(omega[i] * t + phase[i]) : 0.0;
}

}  // namespace core
