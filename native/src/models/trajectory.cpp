// Trajectory FMU (fmus/trajectory/trajectory.py): rest-to-rest quintic, held after tf.
#include "core/blocks.hpp"
#include "models/common.hpp"

namespace native {
namespace {

class Trajectory : public Model {
public:
    explicit Trajectory(Instance& fmu)
        : Model(fmu), nq_(6 + fmu.info.robot.n_joints()), coords_(coordinates(fmu)),
          q_start_(fmu.group("q_start", coords_)), q_end_(fmu.group("q_end", coords_)), t0_(fmu.vr("t0")),
          tf_(fmu.vr("tf")), q_des_(fmu.group("q_des", coords_)), qd_des_(fmu.group("qd_des", coords_)),
          qdd_des_(fmu.group("qdd_des", coords_)), a_(nq_), b_(nq_), q_(nq_), qd_(nq_), qdd_(nq_) {}

    void configure() override {  // TrajectoryConfig.from_parameters
        check_finite_parameters(fmu_);
        const double t0 = fmu_.reals[t0_], tf = fmu_.reals[tf_];
        if (!(tf > t0))
            throw core::ParameterError("tf = " + core::py_repr(tf) + ": must be > t0 = " + core::py_repr(t0));
        load(fmu_, q_start_, a_.data());
        load(fmu_, q_end_, b_.data());
        t0v_ = t0;
        tfv_ = tf;
    }

    void compute_outputs() override {
        core::quintic(fmu_.time, a_.data(), b_.data(), t0v_, tfv_, nq_, q_.data(), qd_.data(), qdd_.data());
        store(fmu_, q_des_, q_.data());
        store(fmu_, qd_des_, qd_.data());
        store(fmu_, qdd_des_, qdd_.data());
    }

    void advance(double, double) override {}

private:
    const int nq_;
    const std::vector<std::string> coords_;
    const std::vector<fmi2ValueReference> q_start_, q_end_;
    const fmi2ValueReference t0_, tf_;
    const std::vector<fmi2ValueReference> q_des_, qd_des_, qdd_des_;
    std::vector<double> a_, b_, q_, qd_, qdd_;
    double t0v_ = 0, tfv_ = 1;
};

}  // namespace

std::unique_ptr<Model> create_model(Instance& fmu) { return std::unique_ptr<Model>(new Trajectory(fmu)); }

}  // namespace native
