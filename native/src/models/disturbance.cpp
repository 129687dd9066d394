// Disturbance FMU (fmus/disturbance/disturbance.py): gain A sin(omega t + phase) per channel.
#include "core/blocks.hpp"
#include "models/common.hpp"

namespace native {
namespace {

class Disturbance : public Model {
public:
    explicit Disturbance(Instance& fmu)
        : Model(fmu), n_(6 + fmu.info.robot.n_joints()), names_(channels(fmu)),
          enabled_(fmu.vr("enabled", Type::Boolean)), gain_(fmu.vr("gain")),
          amplitude_(fmu.group("amplitude", names_)), omega_(fmu.group("omega", names_)),
          phase_(fmu.group("phase", names_)), d_(fmu.group("d", names_)), a_(n_), w_(n_), p_(n_), out_(n_) {}

    void configure() override {  // disturbance_from_parameters
        check_finite_parameters(fmu_);
        load(fmu_, amplitude_, a_.data());
        load(fmu_, omega_, w_.data());
        load(fmu_, phase_, p_.data());
        enabled_value_ = fmu_.booleans[enabled_] != 0;
        gain_value_ = fmu_.reals[gain_];
    }

    void compute_outputs() override {
        core::disturbance(fmu_.time, enabled_value_, gain_value_, a_.data(), w_.data(), p_.data(), n_, out_.data());
        store(fmu_, d_, out_.data());
    }

    void advance(double, double) override {}

private:
    const int n_;
    const std::vector<std::string> names_;
    const fmi2ValueReference enabled_, gain_;
    const std::vector<fmi2ValueReference> amplitude_, omega_, phase_, d_;
    std::vector<double> a_, w_, p_, out_;
    bool enabled_value_ = true;
    double gain_value_ = -1.0;
};

}  // namespace

std::unique_ptr<Model> create_model(Instance& fmu) { return std::unique_ptr<Model>(new Disturbance(fmu)); }

}  // namespace native
