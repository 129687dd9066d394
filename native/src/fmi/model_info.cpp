// The one line compiled per FMU: its model identifier (CMake: NATIVE_MODEL_IDENTIFIER). The
// variables, the GUID and the robot are data in the FMU's resources/native/ (variables.cpp).
#include "fmi/variables.hpp"

#ifndef NATIVE_MODEL_IDENTIFIER
#error "NATIVE_MODEL_IDENTIFIER must name the FMU (Plant, Controller, Trajectory, Disturbance)"
#endif

namespace native {

const char* model_identifier() { return NATIVE_MODEL_IDENTIFIER; }

}  // namespace native
