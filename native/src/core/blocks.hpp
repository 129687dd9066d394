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
constexpr double kMaxAngleStep = 0.1;     // integrator.MAX_ANGLE_STEP (rad per internal step)
constexpr double kMaxSubsteps = 1e6;      // integrator.MAX_SUBSTEPS (bounds the work of a call)
constexpr int kTheta = 4;                 // index of the pitch in x = [q, qd]

// integrator.check_state: finite, not at (or, since `previous`, across) theta = +-pi/2.
void check_state(const double* x, int n, double t, const double* previous);
inline void check_state(const std::vector<double>& x, double t, const std::vector<double>* previous) {
    check_state(x.data(), static_cast<int>(x.size()), t, previous ? previous->data() : nullptr);
}
// integrator.check_stage: an RK4 stage state (stage 2, 3, 4) must be finite and off the singularity.
void check_stage(const double* x, int n, double t, int stage);
// integrator.check_resolved: no angle may move more than kMaxAngleStep in one internal step.
void check_resolved(const double* previous, const double* x, int n, const std::vector<int>& angles, double t,
                    double h);

class PlantCore {
public:
    explicit PlantCore(const RobotDescription& robot) : dyn(robot), nq(dyn.nq()) {
        for (auto* v : {&k1, &k2, &k3, &k4, &stage, &force, &previous}) v->resize(2 * nq);
        for (int i = 0; i < nq; ++i)  // RobotDynamics.angles: phi, theta, psi, the revolute joints
            if (robot.table.coordinates[i].unit == "rad") angles.push_back(i);
    }
    Dynamics dyn;
    const int nq;
    std::vector<int> angles;  // RobotDynamics.angles: the coordinates in rad

    // dx/dt = [qd, qdd] under the physical actuation u (integrator.plant_rhs)
    void rhs(const double* x, const double* u, double* dx);
    // integrator.rk4_step, checking every stage state (check_stage)
    void rk4_step(double t, std::vector<double>& x, const double* u, double h);
    // integrator.integrate over one communication step, in place: substep count bounded, every
    // substep checked (check_state against the previous one, check_resolved)
    void integrate(double t, std::vector<double>& x, const double* u, double step, double max_step);

private:
    std::vector<double> k1, k2, k3, k4, stage, force, previous;
};

struct Gains {
    std::vector<double> kp, ki, ks, g;
};

// spacerobot.control.MODES, in its order
enum class Mode { FSMC, SMC, BLSMC, NFSMC, STSMC, FREE };

// spacerobot.control.ReachingLaw: the parameters of the laws beyond the paper
struct ReachingLaw {
    double boundary_layer = 0.5;
    std::vector<double> singletons;  // NFSMC's 7 output singletons NL..PL
    double st_lambda = 1.5, st_alpha = 1.1;
};

class ControllerLaw {
public:
    ControllerLaw(const RobotDescription& model, Gains gains, Mode mode, FuzzyMap fuzzy,
                  ReachingLaw reaching = ReachingLaw())
        : dyn(model), gains(std::move(gains)), mode(mode), smc(mode == Mode::SMC), fuzzy(std::move(fuzzy)),
          reaching(std::move(reaching)), nq(dyn.nq()) {
        for (auto* v : {&e, &e_dot, &qdd_cmd, &force}) v->resize(nq);
        if (mode == Mode::NFSMC) {  // control.nonlinear_map: the same input sets, its singletons
            nonlinear = this->fuzzy;
            nonlinear.given_singletons = this->reaching.singletons;
            nonlinear.configure();
        }
    }
    ControllerLaw(const RobotDescription& model, Gains gains, bool smc, FuzzyMap fuzzy)
        : ControllerLaw(model, std::move(gains), smc ? Mode::SMC : Mode::FSMC, std::move(fuzzy)) {}
    Dynamics dyn;
    Gains gains;
    Mode mode;
    bool smc;
    FuzzyMap fuzzy, nonlinear;
    ReachingLaw reaching;
    const int nq;
    // (u, s) = SlidingModeController.output(q, qd, q_des, qd_des, qdd_des, e_int, v); v: STSMC's
    // twisting state (nullptr: 0)
    void output(const double* q, const double* qd, const double* q_des, const double* qd_des,
                const double* qdd_des, const double* e_int, double* u, double* s, const double* v = nullptr);
    // control.advance_twisting: v + h alpha sgn(s) for STSMC, s held
    void advance_twisting(double* v, const double* s, double h) const {
        if (mode != Mode::STSMC) return;
        for (int i = 0; i < nq; ++i) v[i] = v[i] + h * reaching.st_alpha * np_sign(s[i]);
    }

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
