// The robot, as the FMU reads it: the robot table (spacerobot/robot_table.py, written into the
// FMU's resources/ by native/build.py) says what the model is made of; the FMU's named scalar
// parameters (base.mass, link2.Iyy, link1.dh_alpha, ...) give the numbers at configure time,
// validated with the rules and messages of spacerobot/robot.py.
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

// A robot table that cannot be read (the message names the file, the line and the reason).
class TableError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct Named {
    std::string name, unit;
};

// How a frame is placed in its parent's: the constant part of a DH row (from the parameters
// <prefix>.dh_*), a mount's frame, or fixed numbers (composed with a mount when mount >= 0).
struct Placement {
    enum Kind { DH, Mount, Fixed } kind = Mount;
    std::string dh;         // DH: parameter prefix (link<k>)
    int mount = -1;         // Mount, Fixed: index in RobotTable::mounts (-1: none)
    double h[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // Fixed: 4x4, row major
};

struct MountSpec {
    std::string name;
    std::string position[3];   // parameter names of the position in the base frame
    double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // fixed, row major
};

struct JointSpec {
    std::string name, coordinate;
    bool prismatic = false;
    int axis = 2;               // 0, 1, 2: aligned with x, y, z; -1: axis_vector
    double axis_vector[3] = {0, 0, 1};
    int parent = -1;            // index of the parent joint, -1: the base
    Placement placement;
    std::string body;           // parameter prefix of the body it carries (link<i>)
    bool body_in_dh = false;    // mass properties given in the DH frame of `body` (else joint frame)
    double lower = 0, upper = 0;  // position limits (+-inf: none)
};

struct FrameSpec {
    std::string name, group;    // group: the output group of its position ("ee", "ee.left")
    // the output groups of its orientation (phi theta psi), velocity and angular velocity
    std::string attitude_group, velocity_group, angular_velocity_group;
    int parent = -1;
    Placement placement;
};

struct RobotTable {
    std::vector<Named> coordinates, channels;
    std::string base = "base";
    std::vector<MountSpec> mounts;
    std::vector<JointSpec> joints;
    std::vector<FrameSpec> end_effectors;
    int n_joints() const { return static_cast<int>(joints.size()); }
    // the line format of spacerobot.robot_table.to_text; throws TableError
    static RobotTable parse(const std::string& text, const std::string& where);
    static RobotTable read(const std::string& path);
};

struct RigidBody {
    double mass = 0;
    double inertia[3] = {0, 0, 0};   // Ixx, Iyy, Izz about the CoM (kg m^2)
    double products[3] = {0, 0, 0};  // Ixy, Ixz, Iyz (kg m^2)
};

struct Link {
    RigidBody body;                  // in the DH frame or the joint frame (JointSpec::body_in_dh)
    double com[3] = {0, 0, 0};       // CoM in the same frame (m)
    bool has_dh = false;
    double alpha = 0, l = 0, d = 0;  // DH row: T = Rz(theta) Tz(d) Tx(l) Rx(alpha)
};

// The numbers of one robot: the table and its parameter values.
struct RobotDescription {
    RobotTable table;
    RigidBody base;
    std::vector<std::vector<double>> mounts;  // position of each mount in the base frame (m)
    std::vector<Link> links;                  // one per joint, coordinate order
    int n_joints() const { return static_cast<int>(links.size()); }
    // the DH row of the link whose parameters have this prefix
    const Link& link(const std::string& prefix) const;
};

// Rebuild from `value("base.mass")`, `value("link2.dh_l")`, ... and validate
// (RobotDescription.from_parameters + validate). Throws ParameterError.
RobotDescription robot_from_parameters(const std::function<double(const std::string&)>& value,
                                       const RobotTable& table);

// The names robot_from_parameters reads, in the order RobotDescription.to_parameters lists them.
std::vector<std::string> robot_parameter_names(const RobotTable& table);

}  // namespace core
