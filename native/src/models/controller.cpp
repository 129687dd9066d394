// Controller FMU (fmus/controller/controller.py): SMC / FSMC and the reaching laws beyond the paper
// (BLSMC, NFSMC, STSMC, FREE) with its own nominal model. Direct feedthrough; the error integral
// and STSMC's state advance in doStep. Equations: fmus/controller/README.md.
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
          output_range_(fmu.vr("fuzzy.output_range")), boundary_layer_(fmu.vr("boundary_layer")),
          singletons_(fmu.group("nonlinear_fuzzy", {"NL", "NM", "NS", "Z", "PS", "PM", "PL"})),
          st_lambda_(fmu.vr("supertwisting.lambda")), st_alpha_(fmu.vr("supertwisting.alpha")),
          e_int_(nq_, 0.0), twist_(nq_, 0.0) {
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
        static const char* const modes[] = {"FSMC", "SMC", "BLSMC", "NFSMC", "STSMC", "FREE"};
        int mode_index = -1;
        for (int k = 0; k < 6; ++k)
            if (mode == modes[k]) mode_index = k;
        if (mode_index < 0)
            throw core::ParameterError("mode = " + py_string_repr(mode) +
                                       ": must be one of FSMC, SMC, BLSMC, NFSMC, STSMC, FREE");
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
        core::ReachingLaw reaching;  // ReachingLaw.validate
        reaching.boundary_layer = fmu_.reals[boundary_layer_];
        reaching.st_lambda = fmu_.reals[st_lambda_];
        reaching.st_alpha = fmu_.reals[st_alpha_];
        const char* names[] = {"boundary_layer", "supertwisting.lambda", "supertwisting.alpha"};
        const double values[] = {reaching.boundary_layer, reaching.st_lambda, reaching.st_alpha};
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(values[k]) || values[k] <= 0)
                throw core::ParameterError(std::string(names[k]) + " = " + core::py_repr(values[k]) +
                                           ": must be a finite number > 0");
        reaching.singletons.resize(7);
        load(fmu_, singletons_, reaching.singletons.data());
        for (int k = 1; k < 7; ++k)
            if (reaching.singletons[k] < reaching.singletons[k - 1]) {
                std::string tuple = "(";
                for (int i = 0; i < 7; ++i) tuple += core::py_repr(reaching.singletons[i]) + (i < 6 ? ", " : ")");
                throw core::ParameterError("nonlinear_fuzzy.* = " + tuple +
                                           ": the singletons NL..PL must not decrease");
            }
        law_.reset(new core::ControllerLaw(model, std::move(gains), static_cast<core::Mode>(mode_index),
                                           std::move(fuzzy), std::move(reaching)));
    }

    void compute_outputs() override {
        if (!law_) throw std::runtime_error("the controller is not configured");
        load(fmu_, q_, q.data());
        load(fmu_, qd_, qd.data());
        load(fmu_, q_des_, q_des.data());
        load(fmu_, qd_des_, qd_des.data());
        load(fmu_, qdd_des_, qdd_des.data());
        law_->output(q.data(), qd.data(), q_des.data(), qd_des.data(), qdd_des.data(), e_int_.data(), u.data(),
                     s.data(), twist_.data());
        store(fmu_, u_, u.data());
        store(fmu_, s_, s.data());
    }

    void advance(double, double h) override {
        load(fmu_, q_, q.data());
        load(fmu_, q_des_, q_des.data());
        if (law_ && law_->mode == core::Mode::STSMC) {  // s at t from the held inputs, e_int before
            load(fmu_, qd_, qd.data());
            load(fmu_, qd_des_, qd_des.data());
            for (int i = 0; i < nq_; ++i)
                s[i] = (qd_des[i] - qd[i]) + law_->gains.kp[i] * (q_des[i] - q[i]) + law_->gains.ki[i] * e_int_[i];
            law_->advance_twisting(twist_.data(), s.data(), h);
        }
        core::integrate_error(e_int_.data(), q_des.data(), q.data(), h, nq_);
    }

    // the error integral, then STSMC's twisting state (6 + n each)
    std::vector<double> internal_state() const override {
        std::vector<double> out = e_int_;
        out.insert(out.end(), twist_.begin(), twist_.end());
        return out;
    }
    void restore_internal_state(const std::vector<double>& s) override {
        if (s.size() != static_cast<size_t>(2 * nq_))
            throw std::runtime_error("a Controller state holds " + std::to_string(2 * nq_) + " numbers, not " +
                                     std::to_string(s.size()));
        e_int_.assign(s.begin(), s.begin() + nq_);
        twist_.assign(s.begin() + nq_, s.end());
    }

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
    const fmi2ValueReference input_range_, width_, output_range_, boundary_layer_;
    const std::vector<fmi2ValueReference> singletons_;
    const fmi2ValueReference st_lambda_, st_alpha_;
    std::unique_ptr<core::ControllerLaw> law_;
    std::vector<double> e_int_, twist_;
    std::vector<double> q, qd, q_des, qd_des, qdd_des, u, s;
};

}  // namespace

std::unique_ptr<Model> create_model(Instance& fmu) { return std::unique_ptr<Model>(new Controller(fmu)); }

}  // namespace native
