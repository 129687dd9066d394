// What the four blocks share: coordinate and channel names, the finite-parameter check.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/pyfloat.hpp"
#include "core/robot.hpp"
#include "fmi/instance.hpp"

namespace native {

// Paper order: x y z phi theta psi th1..thn (spacerobot.config.COORDINATES)
inline std::vector<std::string> coordinates(int n) {
    std::vector<std::string> out = {"x", "y", "z", "phi", "theta", "psi"};
    for (int i = 1; i <= n; ++i) out.push_back("th" + std::to_string(i));
    return out;
}

// Actuation / disturbance channels (spacerobot.config.CHANNELS)
inline std::vector<std::string> channels(int n) {
    std::vector<std::string> out = {"force_x", "force_y", "force_z", "torque_x", "torque_y", "torque_z"};
    for (int i = 1; i <= n; ++i) out.push_back("tau" + std::to_string(i));
    return out;
}

// config._check_finite: the first non-finite Real parameter, in declaration order.
inline void check_finite_parameters(const Instance& fmu) {
    for (fmi2ValueReference vr : fmu.parameters()) {
        const VariableInfo* v = fmu.variable(vr);
        if (v->type == Type::Real && !std::isfinite(fmu.reals[vr]))
            throw core::ParameterError(std::string(v->name) + " = " + core::py_repr(fmu.reals[vr]) +
                                       ": must be a finite number");
    }
}

inline void load(const Instance& fmu, const std::vector<fmi2ValueReference>& vrs, double* out) {
    for (size_t i = 0; i < vrs.size(); ++i) out[i] = fmu.reals[vrs[i]];
}

inline void store(Instance& fmu, const std::vector<fmi2ValueReference>& vrs, const double* in) {
    for (size_t i = 0; i < vrs.size(); ++i) fmu.reals[vrs[i]] = in[i];
}

}  // namespace native
