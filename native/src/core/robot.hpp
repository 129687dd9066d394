// The robot description (spacerobot/robot.py): base body, joint-1 mount, links 1..n, rebuilt
// from the FMU's named scalar parameters and validated with the same rules and messages.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace core {

// A parameter the block refuses; the message names the variable, its value and the rule.
class ParameterError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct RigidBody {
    double mass = 0;
    double inertia[3] = {0, 0, 0};   // Ixx, Iyy, Izz about the CoM, body frame (kg m^2)
    double products[3] = {0, 0, 0};  // Ixy, Ixz, Iyz (kg m^2)
};

struct Link {
    RigidBody body;      // in DH frame i
    double com[3] = {0, 0, 0};  // CoM in DH frame i (m)
    double alpha = 0, l = 0, d = 0;  // DH row: T = Rz(theta) Tz(d) Tx(l) Rx(alpha)
};

struct RobotDescription {
    RigidBody base;
    double mount[3] = {0, 0, 0};  // joint-1 mount point in the base frame (m)
    std::vector<Link> links;
    int n_joints() const { return static_cast<int>(links.size()); }
};

// Rebuild from `value("base.mass")`, `value("link2.dh_l")`, ... and validate
// (RobotDescription.from_parameters + validate). Throws ParameterError.
RobotDescription robot_from_parameters(const std::function<double(const std::string&)>& value,
                                       int n_joints);

// The names robot_from_parameters reads, in the order RobotDescription.to_parameters lists them.
std::vector<std::string> robot_parameter_names(int n_joints);

}  // namespace core
