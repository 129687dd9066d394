// The compiled floor: the fsmc-nominal closed loop (Trajectory -> Controller -> Plant, the
// Disturbance off), 1 ms communication step, with the same cores as the FMUs and no FMI.
//
//   native_floor [stop_s] [step_s] [smc] [disturbance]
//   -> prints "wall_s <s>", "cpu_s <s>" (process CPU time: the wall time of a quiet machine) and
//      the final state
//
// Order as our master's (cosim/algorithm.py, Gauss-Seidel by feedthrough): at t_n read the
// reference and the disturbance, read the plant state, compute the controller output from them,
// then step every block from t_n to t_n + h (plant with u + d held, error integral by Euler).
#include <chrono>
#include <cmath>
#include <string>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "core/blocks.hpp"

namespace {
const double kPi = 3.14159265358979323846;
}

int main(int argc, char** argv) {
    const double stop = argc > 1 ? std::atof(argv[1]) : 20.0;
    const double step = argc > 2 ? std::atof(argv[2]) : 1e-3;
    const bool smc = argc > 3 && std::strcmp(argv[3], "smc") == 0;
    const bool disturbed = argc > 4 && std::strcmp(argv[4], "disturbance") == 0;
    const int n = 3, nq = 6 + n;
    // The paper's robot (spacerobot/data/robot.toml) as its robot table lowers it
    // (spacerobot.robot_table: DH joints th1..th3 about z, link i's body in DH frame i)
    core::RobotDescription robot;
    for (const char* c : {"x", "y", "z"}) robot.table.coordinates.push_back({c, "m"});
    for (const char* c : {"phi", "theta", "psi"}) robot.table.coordinates.push_back({c, "rad"});
    robot.table.channels = robot.table.coordinates;  // names unused by the floor, sizes matter
    core::MountSpec mount;
    robot.table.mounts.push_back(mount);
    robot.mounts.push_back({0.0, 0.0, 0.5});
    robot.base.mass = 100.0;
    robot.base.inertia[0] = robot.base.inertia[1] = robot.base.inertia[2] = 30.0;
    const double masses[] = {8.0, 10.0, 10.0};
    const double inertias[][3] = {{0.2, 0.0064, 0.2}, {0.008, 0.8, 0.8}, {0.008, 0.8, 0.8}};
    const double coms[][3] = {{-0.5, -0.25, 0.0}, {-0.5, 0.0, 0.0}, {-0.5, 0.0, 0.0}};
    const double dh[][3] = {{1.5707963267948966, 0.5, 0.5}, {0.0, 1.0, 0.0}, {0.0, 1.0, 0.0}};
    for (int i = 0; i < n; ++i) {
        const std::string name = "link" + std::to_string(i + 1);
        core::JointSpec joint;
        joint.name = "joint" + std::to_string(i + 1);
        joint.coordinate = "th" + std::to_string(i + 1);
        joint.parent = i - 1;
        joint.placement.kind = i == 0 ? core::Placement::Mount : core::Placement::DH;
        joint.placement.mount = i == 0 ? 0 : -1;
        joint.placement.dh = "link" + std::to_string(i);
        joint.body = name;
        joint.body_in_dh = true;
        joint.lower = -HUGE_VAL;
        joint.upper = HUGE_VAL;
        robot.table.joints.push_back(joint);
        robot.table.coordinates.push_back({joint.coordinate, "rad"});
        robot.table.channels.push_back({joint.coordinate, "N.m"});
        core::Link link;
        link.body.mass = masses[i];
        for (int a = 0; a < 3; ++a) {
            link.body.inertia[a] = inertias[i][a];
            link.com[a] = coms[i][a];
        }
        link.has_dh = true;
        link.alpha = dh[i][0];
        link.l = dh[i][1];
        link.d = dh[i][2];
        robot.links.push_back(link);
    }
    core::FrameSpec ee;
    ee.name = "end_effector";
    ee.group = "ee";
    ee.parent = n - 1;
    ee.placement.kind = core::Placement::DH;
    ee.placement.dh = "link" + std::to_string(n);
    robot.table.end_effectors.push_back(ee);
    const double deg = kPi / 180.0;
    const std::vector<double> q_start = {0.11, 0.2, -0.3, 5 * deg, 20 * deg, 10 * deg, 10 * deg, 10 * deg, 10 * deg};
    const std::vector<double> q_end = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 40 * deg, 60 * deg, -30 * deg};
    // the cases start off the reference by the fitted deviation (spacerobot.scenarios.INITIAL_DEVIATION)
    const double deviation[] = {0.02525, 0.07576, 0.05047, 0.02874, 0.02086, 0.0141, 0.02203, 0.08809, 0.04406};
    core::Gains gains{std::vector<double>(nq, 3.0), std::vector<double>(nq, 1.5), std::vector<double>(nq, 2.0),
                      std::vector<double>(nq, 0.1)};
    core::FuzzyMap fuzzy;
    fuzzy.configure();
    const double amplitude[] = {0.1, 0.01, 0.02, 0.4, 0.3, 0.2, 0.1, 0.108, -0.1};
    const double omega[] = {0.3, 0.1, 0.3, 0.3, 0.1, 0.3, 1.2, 0.1, 0.6};
    const double phase[] = {0.0, kPi / 2, 0.0, 0.0, kPi / 2, 0.0, 0.0, 0.0, 0.0};

    const auto tic = std::chrono::steady_clock::now();
    const std::clock_t cpu_tic = std::clock();
    core::PlantCore plant(robot);
    core::ControllerLaw law(robot, gains, smc, fuzzy);
    std::vector<double> x(2 * nq, 0.0), e_int(nq, 0.0), q_des(nq), qd_des(nq), qdd_des(nq), u(nq), s(nq), d(nq),
        ud(nq);
    for (int i = 0; i < nq; ++i) x[i] = q_start[i] + deviation[i];
    const long steps = static_cast<long>(stop / step + 0.5);
    try {
        for (long k = 0; k <= steps; ++k) {
            const double t = static_cast<double>(k) * step;
            core::quintic(t, q_start.data(), q_end.data(), 0.0, 20.0, nq, q_des.data(), qd_des.data(), qdd_des.data());
            core::disturbance(t, disturbed, -1.0, amplitude, omega, phase, nq, d.data());
            law.output(x.data(), x.data() + nq, q_des.data(), qd_des.data(), qdd_des.data(), e_int.data(), u.data(),
                       s.data());
            if (k == steps) break;
            for (int i = 0; i < nq; ++i) ud[i] = u[i] + d[i];
            std::vector<double> previous = x;
            plant.integrate(t, x, ud.data(), step, 1e-3);
            core::check_state(x, t + step, &previous);
            core::integrate_error(e_int.data(), q_des.data(), previous.data(), step, nq);
        }
    } catch (const std::exception& exc) {
        std::fprintf(stderr, "native_floor: %s\n", exc.what());
        return 1;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - tic).count();
    const double cpu = static_cast<double>(std::clock() - cpu_tic) / CLOCKS_PER_SEC;
    std::printf("wall_s %.6f\ncpu_s %.6f\nsteps %ld\n", wall, cpu, steps);
    for (int i = 0; i < 2 * nq; ++i) std::printf("x[%d] %.17g\n", i, x[i]);
    return 0;
}
