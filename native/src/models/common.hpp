// What the four blocks share: coordinate and channel names (the FMU's robot table), the
// finite-parameter check.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "core/pyfloat.hpp"
#include "core/robot.hpp"
#include "fmi/instance.hpp"

namespace native {

// Paper order: x y z phi theta psi, then the joints' (desc.coordinates(), from the robot table)
inline std::vector<std::string> coordinates(const Instance& fmu) {
    std::vector<std::string> out;
    for (const core::Named& c : fmu.info.robot.coordinates) out.push_back(c.name);
    return out;
}

// Actuation / disturbance channels (desc.channels(), from the robot table)
inline std::vector<std::string> channels(const Instance& fmu) {
    std::vector<std::string> out;
    for (const core::Named& c : fmu.info.robot.channels) out.push_back(c.name);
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
