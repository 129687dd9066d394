// The variable table of one FMU, as native/generate.py writes it from the pythonfmu twin's
// modelDescription.xml (build/native/gen/<Model>/model_variables.hpp).
#pragma once

#include "fmi2/fmi2TypesPlatform.h"

namespace native {

enum class Type { Real, Integer, Boolean, String };
enum class Causality { Parameter, Calculatedparameter, Input, Output, Local, Independent };
enum class Variability { Constant, Fixed, Tunable, Discrete, Continuous };

struct VariableInfo {
    const char* name;
    fmi2ValueReference vr;
    Type type;
    Causality causality;
    Variability variability;
    double start_real;  // Real (and Integer) start
    bool start_boolean;
    const char* start_string;
};

struct ModelInfo {
    const char* model_identifier;
    const char* guid;
    int joints;  // n, the number of arm joints
    const VariableInfo* variables;
    int variable_count;
    const char* const* log_categories;
    int log_category_count;
};

}  // namespace native
