#include "core/robot.hpp"

#include <cmath>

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

}  // namespace

std::vector<std::string> robot_parameter_names(int n_joints) {
    std::vector<std::string> out;
    auto body_names = [&](const std::string& p) {
        for (const char* f : {"mass", "Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"}) out.push_back(p + "." + f);
    };
    body_names("base");
    for (const char* a : {"x", "y", "z"}) out.push_back(std::string("base.mount_") + a);
    for (int i = 1; i <= n_joints; ++i) {
        const std::string p = "link" + std::to_string(i);
        body_names(p);
        for (const char* a : {"x", "y", "z"}) out.push_back(p + ".com_" + a);
        for (const char* f : {"dh_alpha", "dh_l", "dh_d"}) out.push_back(p + "." + f);
    }
    return out;
}

RobotDescription robot_from_parameters(const std::function<double(const std::string&)>& value,
                                       int n_joints) {
    RobotDescription r;
    r.base = body(value, "base");
    const char* axes[] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) r.mount[a] = value(std::string("base.mount_") + axes[a]);
    for (int i = 1; i <= n_joints; ++i) {
        const std::string p = "link" + std::to_string(i);
        Link link;
        link.body = body(value, p);
        for (int a = 0; a < 3; ++a) link.com[a] = value(p + ".com_" + axes[a]);
        link.alpha = value(p + ".dh_alpha");
        link.l = value(p + ".dh_l");
        link.d = value(p + ".dh_d");
        r.links.push_back(link);
    }
    // RobotDescription.validate
    validate_body(r.base, "base");
    for (int a = 0; a < 3; ++a) check_finite(std::string("base.mount_") + axes[a], r.mount[a]);
    if (r.links.empty()) throw ParameterError("links: the robot needs at least one link");
    for (int i = 1; i <= n_joints; ++i) {
        const std::string p = "link" + std::to_string(i);
        const Link& link = r.links[i - 1];
        validate_body(link.body, p);
        for (int a = 0; a < 3; ++a) check_finite(p + ".com_" + axes[a], link.com[a]);
        check_finite(p + ".dh_alpha", link.alpha);
        check_finite(p + ".dh_l", link.l);
        check_finite(p + ".dh_d", link.d);
    }
    return r;
}

}  // namespace core
