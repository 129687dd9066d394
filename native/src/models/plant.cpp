// Plant FMU (fmus/plant/plant.py): the free-flying robot, RK4 inside. Equations:
// fmus/plant/README.md.
#include <algorithm>
#include <memory>

#include "core/blocks.hpp"
#include "models/common.hpp"

namespace native {
namespace {

class Plant : public Model {
public:
    explicit Plant(Instance& fmu)
        : Model(fmu), n_(fmu.info.robot.n_joints()), nq_(6 + n_), coords_(coordinates(fmu)),
          q_(fmu.group("q", coords_)), qd_(fmu.group("qd", coords_)), q0_(fmu.group("q0", coords_)),
          qd0_(fmu.group("qd0", coords_)), u_(fmu.group("u", channels(fmu))), d_(fmu.group("d", channels(fmu))),
          momentum_(fmu.group("momentum", {"x", "y", "z"})),
          angular_(fmu.group("angular_momentum", {"x", "y", "z"})), kinetic_(fmu.vr("kinetic_energy")),
          max_step_(fmu.vr("max_step")), robot_names_(core::robot_parameter_names(fmu.info.robot)) {
        for (const auto& name : robot_names_) fmu.vr(name);  // every robot parameter exists
        for (const core::FrameSpec& f : fmu.info.robot.end_effectors) {  // four groups per frame
            ee_.push_back(fmu.group(f.group, {"x", "y", "z"}));
            ee_.push_back(fmu.group(f.attitude_group, {"phi", "theta", "psi"}));
            ee_.push_back(fmu.group(f.velocity_group, {"x", "y", "z"}));
            ee_.push_back(fmu.group(f.angular_velocity_group, {"x", "y", "z"}));
        }
        derived_.assign(fmu.reals.size(), false);
        for (const auto& group : ee_)
            for (fmi2ValueReference v : group) derived_[v] = true;
        for (const auto* group : {&momentum_, &angular_})
            for (fmi2ValueReference v : *group) derived_[v] = true;
        derived_[kinetic_] = true;
        u_sum_.resize(nq_);
    }

    // PlantConfig.from_parameters, RobotDynamics, and the initial state while not initialized
    void configure() override {
        check_finite_parameters(fmu_);
        const core::RobotDescription robot =
            core::robot_from_parameters([this](const std::string& name) { return fmu_.real(name); },
                                        fmu_.info.robot);
        const double max_step = fmu_.reals[max_step_];  // PlantConfig.MAX_STEP_RANGE
        if (!(1e-6 <= max_step && max_step <= 1.0))
            throw core::ParameterError("max_step = " + core::py_repr(max_step) + ": must be in [1e-06, 1] s");
        plant_.reset(new core::PlantCore(robot));
        max_step_value_ = max_step;
        if (!fmu_.initialized) {
            state_.resize(2 * nq_);
            load(fmu_, q0_, state_.data());
            load(fmu_, qd0_, state_.data() + nq_);
            try {
                core::check_state(state_, fmu_.time, nullptr);
            } catch (const core::SimulationError& exc) {
                throw core::ParameterError(exc.what());
            }
        }
    }

    void compute_outputs() override {
        store(fmu_, q_, state_.data());
        store(fmu_, qd_, state_.data() + nq_);
    }

    bool is_derived(fmi2ValueReference vr) const override { return vr < derived_.size() && derived_[vr]; }

    void compute_derived() override {
        if (!plant_) throw std::runtime_error("the model is not configured");
        const double* q = state_.data();
        const double* qd = state_.data() + nq_;
        double state[12], linear[3], angular[3];
        for (size_t k = 0; 4 * k < ee_.size(); ++k) {  // fmus/plant/plant.py END_EFFECTOR
            plant_->dyn.end_effector_state(static_cast<int>(k), q, qd, state);
            for (int i = 0; i < 4; ++i) store(fmu_, ee_[4 * k + i], state + 3 * i);
        }
        plant_->dyn.momentum(q, qd, linear, angular);
        store(fmu_, momentum_, linear);
        store(fmu_, angular_, angular);
        fmu_.reals[kinetic_] = plant_->dyn.kinetic_energy(q, qd);
    }

    void advance(double t, double h) override {
        if (!plant_ || state_.size() != static_cast<size_t>(2 * nq_))
            throw std::runtime_error("the plant is not configured");
        for (int i = 0; i < nq_; ++i) u_sum_[i] = fmu_.reals[u_[i]] + fmu_.reals[d_[i]];
        std::vector<double> x = state_;
        try {
            plant_->integrate(t, x, u_sum_.data(), h, max_step_value_);
            core::check_state(x, t + h, &state_);
        } catch (const core::SimulationError& exc) {
            throw StepError(exc.what());
        }
        state_.swap(x);
        report_limits(t + h);
    }

    // Plant._report_limits: a warning when a joint leaves its position limits (URDF robots)
    void report_limits(double t) {
        std::vector<int> outside;
        for (int k = 0; k < n_; ++k) {
            const core::JointSpec& j = fmu_.info.robot.joints[k];
            const double v = state_[6 + k];
            if (v < j.lower || v > j.upper) outside.push_back(k);
        }
        for (int k : outside) {
            if (std::find(outside_.begin(), outside_.end(), k) != outside_.end()) continue;
            const core::JointSpec& j = fmu_.info.robot.joints[k];
            const core::Named& c = fmu_.info.robot.coordinates[6 + k];
            fmu_.log(fmi2Warning, "t = " + core::py_repr(t) + " s: joint " + c.name + " = " +
                                      core::py_repr(state_[6 + k]) + " " + c.unit + " is outside its limits [" +
                                      core::py_repr(j.lower) + ", " + core::py_repr(j.upper) + "]");
        }
        outside_.swap(outside);
    }

    std::vector<double> internal_state() const override { return state_; }
    void restore_internal_state(const std::vector<double>& s) override {
        if (s.size() != static_cast<size_t>(2 * nq_))  // an edited state: never index past it
            throw std::runtime_error("a Plant state holds " + std::to_string(2 * nq_) + " numbers (q, qd), not " +
                                     std::to_string(s.size()));
        for (double v : s)
            if (!std::isfinite(v)) throw std::runtime_error("a Plant state holds a non-finite number");
        state_ = s;
    }

private:
    const int n_, nq_;
    const std::vector<std::string> coords_;
    const std::vector<fmi2ValueReference> q_, qd_, q0_, qd0_, u_, d_, momentum_, angular_;
    // per end-effector frame, four groups: position, attitude, velocity, angular velocity
    std::vector<std::vector<fmi2ValueReference>> ee_;
    std::vector<int> outside_;                         // joints outside their limits (last step)
    const fmi2ValueReference kinetic_, max_step_;
    const std::vector<std::string> robot_names_;
    std::vector<bool> derived_;
    std::unique_ptr<core::PlantCore> plant_;
    double max_step_value_ = 1e-3;
    std::vector<double> state_, u_sum_;
};

}  // namespace

std::unique_ptr<Model> create_model(Instance& fmu) { return std::unique_ptr<Model>(new Plant(fmu)); }

}  // namespace native
