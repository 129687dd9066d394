// Controller FMU (fmus/controller/controller.py): SMC / FSMC with its own nominal model.
// Direct feedthrough; the error integral advances in doStep. Equations: fmus/controller/README.md.
#include <memory>

#include "core/blocks.hpp"
#include "models/common.hpp"

namespace native {
namespace {

class Controller : public Model {
public:
    explicit Controller(Instance& fmu)
        : Model(fmu), n_(fmu.info.robot.n_joints()), nq_(6 + n_), coords_(coordinates(fmu)),
          q_(fmu.group("q", coords_)), qd_(fmu.group("qd", coords_)), q_des_(fmu.group("q_des", coords_)),
          qd_des_(fmu.group("qd_des", coords_)), qdd_des_(fmu.group("qdd_des", coords_)),
          u_(fmu.group("u", channels(fmu))), s_(fmu.group("s", coords_)), mode_(fmu.vr("mode", Type::String)),
          kp_(fmu.group("Kp", coords_)), ki_(fmu.group("Ki", coords_)), ks_(fmu.group("Ks", coords_)),
          g_(fmu.group("G", coords_)), input_range_(fmu.vr("fuzzy.input_range")), width_(fmu.vr("fuzzy.width")),
          output_range_(fmu.vr("fuzzy.output_range")), e_int_(nq_, 0.0) {
        for (const auto& name : core::robot_parameter_names(fmu.info.robot)) fmu.vr("model." + name);
        for (auto* v : {&q, &qd, &q_des, &qd_des, &qdd_des, &u, &s}) v->resize(nq_);
    }

    bool feedthrough() const override { return true; }

    // ControllerConfig.from_parameters + SlidingModeController, checks in the twin's order:
    // finite, the nominal model, the fuzzy map, the mode, the gains
    void configure() override {
        check_finite_parameters(fmu_);
        core::RobotDescription model;
        try {
            model = core::robot_from_parameters([this](const std::string& name) { return fmu_.real("model." + name); },
                                                fmu_.info.robot);
        } catch (const core::ParameterError& exc) {
            throw core::ParameterError(std::string("model.") + exc.what());
        }
        core::FuzzyMap fuzzy;
        fuzzy.input_range = fmu_.reals[input_range_];
        fuzzy.width = fmu_.reals[width_];
        fuzzy.output_range = fmu_.reals[output_range_];
        fuzzy.configure();
        const std::string& mode = fmu_.strings[mode_];
        if (mode != "FSMC" && mode != "SMC")
            throw core::ParameterError("mode = " + py_string_repr(mode) + ": must be one of FSMC, SMC");
        core::Gains gains;  // Gains.validate: Kp > 0; Ki, Ks, G >= 0; Ks + G > 0
        const char* labels[] = {"Kp", "Ki", "Ks", "G"};
        std::vector<double>* vectors[] = {&gains.kp, &gains.ki, &gains.ks, &gains.g};
        const std::vector<fmi2ValueReference>* vrs[] = {&kp_, &ki_, &ks_, &g_};
        for (int k = 0; k < 4; ++k) {
            vectors[k]->resize(nq_);
            load(fmu_, *vrs[k], vectors[k]->data());
            for (int i = 0; i < nq_; ++i) {
                const double v = (*vectors[k])[i];
                const std::string name = std::string(labels[k]) + "." + coords_[i];
                if (!std::isfinite(v))
                    throw core::ParameterError(name + " = " + core::py_repr(v) + ": must be a finite number");
                if (v < 0 || (v == 0 && k == 0))
                    throw core::ParameterError(name + " = " + core::py_repr(v) + ": gain must be finite and " +
                                               (k == 0 ? "> 0" : ">= 0"));
            }
        }
        for (int i = 0; i < nq_; ++i)
            if (gains.ks[i] == 0 && gains.g[i] == 0)
                throw core::ParameterError("Ks." + coords_[i] + " = 0.0 and G." + coords_[i] +
                                           " = 0.0: at least one reaching gain must be > 0");
        law_.reset(new core::ControllerLaw(model, std::move(gains), mode == "SMC", std::move(fuzzy)));
    }

    void compute_outputs() override {
        if (!law_) throw std::runtime_error("the controller is not configured");
        load(fmu_, q_, q.data());
        load(fmu_, qd_, qd.data());
        load(fmu_, q_des_, q_des.data());
        load(fmu_, qd_des_, qd_des.data());
        load(fmu_, qdd_des_, qdd_des.data());
        law_->output(q.data(), qd.data(), q_des.data(), qd_des.data(), qdd_des.data(), e_int_.data(), u.data(),
                     s.data());
        store(fmu_, u_, u.data());
        store(fmu_, s_, s.data());
    }

    void advance(double, double h) override {
        load(fmu_, q_, q.data());
        load(fmu_, q_des_, q_des.data());
        core::integrate_error(e_int_.data(), q_des.data(), q.data(), h, nq_);
    }

    std::vector<double> internal_state() const override { return e_int_; }
    void restore_internal_state(const std::vector<double>& s) override { e_int_ = s; }

private:
    static std::string py_string_repr(const std::string& s) {
        return (s.find('\'') != std::string::npos && s.find('"') == std::string::npos) ? "\"" + s + "\""
                                                                                        : "'" + s + "'";
    }
    const int n_, nq_;
    const std::vector<std::string> coords_;
    const std::vector<fmi2ValueReference> q_, qd_, q_des_, qd_des_, qdd_des_, u_, s_;
    const fmi2ValueReference mode_;
    const std::vector<fmi2ValueReference> kp_, ki_, ks_, g_;
    const fmi2ValueReference input_range_, width_, output_range_;
    std::unique_ptr<core::ControllerLaw> law_;
    std::vector<double> e_int_;
    std::vector<double> q, qd, q_des, qd_des, qdd_des, u, s;
};

}  // namespace

std::unique_ptr<Model> create_model(Instance& fmu) { return std::unique_ptr<Model>(new Controller(fmu)); }

}  // namespace native
