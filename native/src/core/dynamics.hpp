// Rigid-body dynamics of the free-flying robot in the paper's coordinates (spacerobot/dynamics.py),
// zero gravity:  H(q) qdd + C(q, qd) qd = Q,  q = [x, y, z, phi, theta, psi, th1..thn].
//
// The engine is pinocchio's C++ API; the model is built from the robot table exactly as
// spacerobot.robot_table.model_from_table does it, which is build_model's model (base chain
// PX PY PZ RZ RY RX carrying the base body, the table's joints, placements, bodies and
// end-effector frames). pinocchio's chain order is (x, y, z, psi, theta, phi, th...): every method
// takes and returns paper-order arrays and permutes at its boundary. The heavy pinocchio headers
// stay inside dynamics.cpp (one translation unit, shared by the Plant and the Controller).
#pragma once

#include <memory>
#include <string>

#include "core/robot.hpp"

namespace core {

class Dynamics {
public:
    explicit Dynamics(const RobotDescription& desc);
    ~Dynamics();
    Dynamics(const Dynamics&) = delete;
    Dynamics& operator=(const Dynamics&) = delete;

    int nq() const { return nq_; }
    // qdd = H^-1 (Q - C qd): articulated-body algorithm (pinocchio::aba)
    void forward_dynamics(const double* q, const double* qd, const double* force, double* qdd);
    // Q = H qdd + C qd: recursive Newton-Euler (pinocchio::rnea)
    void inverse_dynamics(const double* q, const double* qd, const double* qdd, double* force);
    // Q with zero base entries giving the joints qdd_cmd[6:] with the base free (control.py, FREE)
    void free_floating_force(const double* q, const double* qd, const double* qdd_cmd, double* force);
    // the robot table's end-effector frames (RobotTable::end_effectors, in order)
    int end_effectors() const;
    // position (m, inertial frame) of end-effector frame k
    void end_effector_position(int k, const double* q, double* p);
    // RobotDynamics.end_effector_state: position (m), orientation as the base's Euler angles
    // phi theta psi (rad), velocity of the origin (m/s), angular velocity (rad/s), all inertial
    void end_effector_state(int k, const double* q, const double* qd, double* out12);
    // total linear momentum (kg m/s), angular momentum about the system CoM (kg m^2/s), inertial
    void momentum(const double* q, const double* qd, double* linear, double* angular);
    // T = qd^T H qd / 2 (J)
    double kinetic_energy(const double* q, const double* qd);

    // How the base is modelled in this build ("chain PX PY PZ RZ RY RX" or
    // "Translation + SphericalZYX") and which joint collection the templates use.
    static std::string variant();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    int nq_;
};

}  // namespace core
