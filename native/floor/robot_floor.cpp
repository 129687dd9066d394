// The compiled floor of any robot: the closed loop (Trajectory -> Controller -> Plant, no
// disturbance) with the same cores as the native FMUs and no FMI, built from the robot and the
// start values that a set of native FMUs carries (each FMU's resources/native/).
//
//   native_robot_floor DIR STOP STEP [fsmc|smc]
//     DIR: the native FMUs unzipped, DIR/Plant/resources, DIR/Controller/resources,
//          DIR/Trajectory/resources (verification/native_bench.py unzips them)
//   -> prints "wall_s <s>", "cpu_s <s>", "steps <n>" and the final state
//
// The values are the FMUs' start values (a robot's fsmc/smc variants change only the mode and
// switch the disturbance off), so the loop is the variant's closed loop through our master.
// Order as native/floor/floor.cpp and our master's Gauss-Seidel step.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "core/blocks.hpp"
#include "fmi/variables.hpp"

namespace native {
// load_model_info checks the table is this binary's model: the floor reads three of them
static const char* g_model = "Plant";
const char* model_identifier() { return g_model; }
}  // namespace native

namespace {

struct Starts {
    std::shared_ptr<const native::ModelInfo> info;
    std::map<std::string, double> real;
    std::map<std::string, std::string> text;

    Starts(const std::string& dir, const char* model) {
        native::g_model = model;
        info = native::load_model_info(dir + "/" + model + "/resources");
        for (const auto& v : info->variables) {
            if (v.type == native::Type::String) text[v.name] = v.start_string;
            else real[v.name] = v.start_real;
        }
    }
    double operator()(const std::string& name) const {
        auto it = real.find(name);
        if (it == real.end()) throw std::runtime_error("no start value of " + name);
        return it->second;
    }
    std::vector<double> vector(const std::string& prefix) const {
        std::vector<double> out;
        for (const auto& c : info->robot.coordinates) out.push_back((*this)(prefix + "." + c.name));
        return out;
    }
};

}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: native_robot_floor DIR STOP STEP [fsmc|smc]\n");
        return 2;
    }
    const std::string dir = argv[1];
    const double stop = std::atof(argv[2]), step = std::atof(argv[3]);
    const bool smc = argc > 4 && std::strcmp(argv[4], "smc") == 0;
    try {
        const Starts plant(dir, "Plant"), controller(dir, "Controller"), trajectory(dir, "Trajectory");
        const int nq = static_cast<int>(plant.info->robot.coordinates.size());
        const core::RobotDescription robot = core::robot_from_parameters(plant, plant.info->robot);
        const core::RobotDescription model = core::robot_from_parameters(
            [&](const std::string& name) { return controller("model." + name); }, controller.info->robot);
        core::Gains gains{controller.vector("Kp"), controller.vector("Ki"), controller.vector("Ks"),
                          controller.vector("G")};
        core::FuzzyMap fuzzy;
        fuzzy.input_range = controller("fuzzy.input_range");
        fuzzy.width = controller("fuzzy.width");
        fuzzy.output_range = controller("fuzzy.output_range");
        fuzzy.configure();
        const std::vector<double> q_start = trajectory.vector("q_start"), q_end = trajectory.vector("q_end");
        const double t0 = trajectory("t0"), tf = trajectory("tf");
        const std::vector<double> q0 = plant.vector("q0"), qd0 = plant.vector("qd0");
        const double max_step = plant("max_step");

        const auto tic = std::chrono::steady_clock::now();
        const std::clock_t cpu_tic = std::clock();
        core::PlantCore core_plant(robot);
        core::ControllerLaw law(model, gains, smc, fuzzy);
        std::vector<double> x(2 * nq), e_int(nq, 0.0), q_des(nq), qd_des(nq), qdd_des(nq), u(nq), s(nq);
        for (int i = 0; i < nq; ++i) x[i] = q0[i], x[nq + i] = qd0[i];
        const long steps = static_cast<long>(stop / step + 0.5);
        for (long k = 0; k <= steps; ++k) {
            const double t = static_cast<double>(k) * step;
            core::quintic(t, q_start.data(), q_end.data(), t0, tf, nq, q_des.data(), qd_des.data(), qdd_des.data());
            law.output(x.data(), x.data() + nq, q_des.data(), qd_des.data(), qdd_des.data(), e_int.data(), u.data(),
                       s.data());
            if (k == steps) break;
            std::vector<double> previous = x;
            core_plant.integrate(t, x, u.data(), step, max_step);
            core::check_state(x, t + step, &previous);
            core::integrate_error(e_int.data(), q_des.data(), previous.data(), step, nq);
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - tic).count();
        const double cpu = static_cast<double>(std::clock() - cpu_tic) / CLOCKS_PER_SEC;
        std::printf("wall_s %.6f\ncpu_s %.6f\nsteps %ld\n", wall, cpu, steps);
        for (int i = 0; i < 2 * nq; ++i) std::printf("x[%d] %.17g\n", i, x[i]);
    } catch (const std::exception& exc) {
        std::fprintf(stderr, "native_robot_floor: %s\n", exc.what());
        return 1;
    }
    return 0;
}
