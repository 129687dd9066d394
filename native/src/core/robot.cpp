#include "core/robot.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "core/pyfloat.hpp"

namespace core {
namespace {

void check_finite(const std::string& name, double v) {
    if (!std::isfinite(v)) throw ParameterError(name + " = " + py_repr(v) + ": must be a finite number");
}

std::string tuple3(const double* v) {
    return "(" + py_repr(v[0]) + ", " + py_repr(v[1]) + ", " + py_repr(v[2]) + ")";
}

// RigidBody.validate: finite, mass > 0, inertia positive definite, triangle inequality.
void validate_body(const RigidBody& b, const std::string& name) {
    check_finite(name + ".mass", b.mass);
    const char* moments[] = {"Ixx", "Iyy", "Izz"};
    const char* products[] = {"Ixy", "Ixz", "Iyz"};
    for (int i = 0; i < 3; ++i) check_finite(name + "." + moments[i], b.inertia[i]);
    for (int i = 0; i < 3; ++i) check_finite(name + "." + products[i], b.products[i]);
    if (b.mass <= 0) throw ParameterError(name + ".mass = " + py_repr(b.mass) + ": must be > 0 kg");
    Eigen::Matrix3d m;
    m << b.inertia[0], b.products[0], b.products[1],
         b.products[0], b.inertia[1], b.products[2],
         b.products[1], b.products[2], b.inertia[2];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(m, Eigen::EigenvaluesOnly);
    Eigen::Vector3d ev = solver.eigenvalues();  // ascending, as numpy's eigvalsh
    const std::string what = name + ".inertia = " + tuple3(b.inertia) + ", products = " + tuple3(b.products);
    if (ev[0] <= 0)
        throw ParameterError(what + ": not positive definite (smallest principal moment " + py_g(ev[0], 6) +
                             " kg m^2)");
    const double tol = 1e-12 * ev[2];
    if (ev[0] + ev[1] < ev[2] - tol) {
        double r[3];
        for (int i = 0; i < 3; ++i) r[i] = std::round(ev[i] * 1e12) / 1e12;
        throw ParameterError(what + ": principal moments " + tuple3(r) +
                             " violate the triangle inequality I1 + I2 >= I3");
    }
}

RigidBody body(const std::function<double(const std::string&)>& value, const std::string& p) {
    RigidBody b;
    b.mass = value(p + ".mass");
    b.inertia[0] = value(p + ".Ixx");
    b.inertia[1] = value(p + ".Iyy");
    b.inertia[2] = value(p + ".Izz");
    b.products[0] = value(p + ".Ixy");
    b.products[1] = value(p + ".Ixz");
    b.products[2] = value(p + ".Iyz");
    return b;
}

// -- the line format (spacerobot.robot_table.to_text) ------------------------------------------
class Line {
public:
    Line(const std::string& text, const std::string& where) : in_(text), where_(where) {}
    std::string word(const char* what) {
        std::string w;
        if (!(in_ >> w)) fail(std::string("missing ") + what);
        return w;
    }
    double number(const char* what) {  // %016x of the IEEE bits
        const std::string w = word(what);
        char* end = nullptr;
        const unsigned long long bits = std::strtoull(w.c_str(), &end, 16);
        if (w.size() != 16 || *end) fail(std::string(what) + " '" + w + "' is not 16 hex digits");
        double v;
        const std::uint64_t b = bits;
        std::memcpy(&v, &b, sizeof v);
        return v;
    }
    int integer(const char* what) {
        const std::string w = word(what);
        char* end = nullptr;
        const long v = std::strtol(w.c_str(), &end, 10);
        if (w.empty() || *end) fail(std::string(what) + " '" + w + "' is not an integer");
        return static_cast<int>(v);
    }
    void end() {
        std::string w;
        if (in_ >> w) fail("unexpected '" + w + "'");
    }
    [[noreturn]] void fail(const std::string& why) const { throw TableError(where_ + ": " + why); }

private:
    std::istringstream in_;
    std::string where_;
};

Placement placement(Line& line) {
    Placement p;
    const std::string kind = line.word("placement");
    if (kind == "dh") {
        p.kind = Placement::DH;
        p.dh = line.word("DH prefix");
    } else if (kind == "mount") {
        p.kind = Placement::Mount;
        p.mount = line.integer("mount");
    } else if (kind == "fixed") {
        p.kind = Placement::Fixed;
        p.mount = line.integer("mount");
        for (double& x : p.h) x = line.number("placement");
    } else {
        line.fail("placement '" + kind + "' is none of dh, mount, fixed");
    }
    return p;
}

void check_placement(const Placement& p, const RobotTable& t, Line& line) {
    if ((p.kind != Placement::DH && p.mount >= static_cast<int>(t.mounts.size())) ||
        (p.kind == Placement::Mount && p.mount < 0) || p.mount < -1)
        line.fail("mount " + std::to_string(p.mount) + " is not one of the table's mounts");
}

}  // namespace

RobotTable RobotTable::parse(const std::string& text, const std::string& where) {
    RobotTable t;
    t.mounts.clear();
    std::istringstream lines(text);
    std::string raw;
    int number = 0;
    bool header = false;
    while (std::getline(lines, raw)) {
        ++number;
        if (raw.empty() || raw[0] == '#') continue;
        Line line(raw, where + ", line " + std::to_string(number));
        const std::string key = line.word("record");
        if (!header) {
            if (key != "robot-table" || line.integer("format") != 2)
                line.fail("not a robot table of format 2 (spacerobot.robot_table.to_text)");
            header = true;
        } else if (key == "coordinate" || key == "channel") {
            Named n;
            n.name = line.word("name");
            n.unit = line.word("unit");
            (key == "coordinate" ? t.coordinates : t.channels).push_back(n);
        } else if (key == "base") {
            t.base = line.word("base prefix");
        } else if (key == "mount") {
            MountSpec m;
            m.name = line.word("mount name");
            for (auto& p : m.position) p = line.word("mount position parameter");
            for (double& r : m.rotation) r = line.number("mount rotation");
            t.mounts.push_back(m);
        } else if (key == "joint") {
            JointSpec j;
            j.name = line.word("joint name");
            j.coordinate = line.word("coordinate");
            const std::string kind = line.word("kind");
            if (kind != "revolute" && kind != "prismatic")
                line.fail("joint " + j.name + ": kind '" + kind + "' is not revolute or prismatic");
            j.prismatic = kind == "prismatic";
            const std::string axis = line.word("axis");
            if (axis == "X" || axis == "Y" || axis == "Z") {
                j.axis = axis[0] - 'X';
                for (int a = 0; a < 3; ++a) j.axis_vector[a] = a == j.axis ? 1.0 : 0.0;
            } else if (axis == "U") {
                j.axis = -1;
                for (double& a : j.axis_vector) a = line.number("axis");
            } else {
                line.fail("joint " + j.name + ": axis '" + axis + "' is none of X, Y, Z, U");
            }
            j.parent = line.integer("parent");
            if (j.parent < -1 || j.parent >= static_cast<int>(t.joints.size()))
                line.fail("joint " + j.name + ": parent " + std::to_string(j.parent) + " is not an earlier joint");
            j.placement = placement(line);
            check_placement(j.placement, t, line);
            j.body = line.word("body prefix");
            const std::string frame = line.word("body frame");
            if (frame != "dh" && frame != "joint") line.fail("body frame '" + frame + "' is not dh or joint");
            j.body_in_dh = frame == "dh";
            j.lower = line.number("lower limit");
            j.upper = line.number("upper limit");
            t.joints.push_back(j);
        } else if (key == "ee") {
            FrameSpec f;
            f.name = line.word("frame name");
            f.group = line.word("output group");
            f.attitude_group = line.word("attitude output group");
            f.velocity_group = line.word("velocity output group");
            f.angular_velocity_group = line.word("angular velocity output group");
            f.parent = line.integer("parent");
            f.placement = placement(line);
            check_placement(f.placement, t, line);
            t.end_effectors.push_back(f);
        } else {
            line.fail("unknown record '" + key + "'");
        }
        line.end();
    }
    if (!header) throw TableError(where + ": empty (not a robot table)");
    const size_t n = t.joints.size();
    if (n == 0) throw TableError(where + ": the robot has no joint");
    if (t.coordinates.size() != 6 + n || t.channels.size() != 6 + n)
        throw TableError(where + ": " + std::to_string(t.coordinates.size()) + " coordinates and " +
                         std::to_string(t.channels.size()) + " channels for " + std::to_string(n) +
                         " joints (need 6 + n of each)");
    for (const FrameSpec& f : t.end_effectors)
        if (f.parent < -1 || f.parent >= static_cast<int>(n))
            throw TableError(where + ": end effector " + f.name + ": parent " + std::to_string(f.parent));
    return t;
}

RobotTable RobotTable::read(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw TableError(path + ": cannot be read (the FMU's robot table, resources/)");
    std::ostringstream text;
    text << f.rdbuf();
    return parse(text.str(), path);
}

namespace {
// the prefixes whose DH rows the table uses (body frames, placements), in first use
bool uses_dh(const RobotTable& t, const std::string& prefix) {
    for (const JointSpec& j : t.joints) {
        if (j.body == prefix && j.body_in_dh) return true;
        if (j.placement.kind == Placement::DH && j.placement.dh == prefix) return true;
    }
    for (const FrameSpec& f : t.end_effectors)
        if (f.placement.kind == Placement::DH && f.placement.dh == prefix) return true;
    return false;
}
}  // namespace

const Link& RobotDescription::link(const std::string& prefix) const {
    for (size_t i = 0; i < links.size(); ++i)
        if (table.joints[i].body == prefix) return links[i];
    throw ParameterError(prefix + ": no such link in the robot table");
}

std::vector<std::string> robot_parameter_names(const RobotTable& t) {
    std::vector<std::string> out;
    auto body_names = [&](const std::string& p) {
        for (const char* f : {"mass", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"}) out.push_back(p + "." + f);
    };
    body_names(t.base);
    for (const MountSpec& m : t.mounts)
        for (const auto& p : m.position) out.push_back(p);
    for (const JointSpec& j : t.joints) {
        body_names(j.body);
        for (const char* a : {"x", "y", "z"}) out.push_back(j.body + ".com_" + a);
        if (uses_dh(t, j.body))
            for (const char* f : {"dh_alpha", "dh_l", "dh_d"}) out.push_back(j.body + "." + f);
    }
    return out;
}

RobotDescription robot_from_parameters(const std::function<double(const std::string&)>& value,
                                       const RobotTable& table) {
    RobotDescription r;
    r.table = table;
    r.base = body(value, table.base);
    const char* axes[] = {"x", "y", "z"};
    for (const MountSpec& m : table.mounts) {
        std::vector<double> p(3);
        for (int a = 0; a < 3; ++a) p[a] = value(m.position[a]);
        r.mounts.push_back(p);
    }
    for (const JointSpec& j : table.joints) {
        Link link;
        link.body = body(value, j.body);
        for (int a = 0; a < 3; ++a) link.com[a] = value(j.body + ".com_" + axes[a]);
        link.has_dh = uses_dh(table, j.body);
        if (link.has_dh) {
            link.alpha = value(j.body + ".dh_alpha");
            link.l = value(j.body + ".dh_l");
            link.d = value(j.body + ".dh_d");
        }
        r.links.push_back(link);
    }
    // RobotDescription.validate
    validate_body(r.base, table.base);
    for (size_t m = 0; m < table.mounts.size(); ++m)
        for (int a = 0; a < 3; ++a) check_finite(table.mounts[m].position[a], r.mounts[m][a]);
    if (r.links.empty()) throw ParameterError("links: the robot needs at least one link");
    for (size_t i = 0; i < r.links.size(); ++i) {
        const std::string& p = table.joints[i].body;
        const Link& link = r.links[i];
        validate_body(link.body, p);
        for (int a = 0; a < 3; ++a) check_finite(p + ".com_" + axes[a], link.com[a]);
        if (link.has_dh) {
            check_finite(p + ".dh_alpha", link.alpha);
            check_finite(p + ".dh_l", link.l);
            check_finite(p + ".dh_d", link.d);
        }
    }
    return r;
}

}  // namespace core
