// The variable table of one FMU, read at fmi2Instantiate from the FMU's resources/native/
// (variables.txt, written by native/generate.py from the pythonfmu twin's modelDescription.xml,
// and robot.txt, the robot table of spacerobot/robot_table.py). Nothing about the robot or the
// variables is compiled in: one binary serves every robot.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/robot.hpp"
#include "fmi2/fmi2TypesPlatform.h"

namespace native {

enum class Type { Real, Integer, Boolean, String };
enum class Causality { Parameter, Calculatedparameter, Input, Output, Local, Independent };
enum class Variability { Constant, Fixed, Tunable, Discrete, Continuous };

struct VariableInfo {
    std::string name;
    fmi2ValueReference vr;
    Type type;
    Causality causality;
    Variability variability;
    double start_real;  // Real (and Integer) start
    bool start_boolean;
    bool has_start_string;
    std::string start_string;
};

struct ModelInfo {
    std::string model_identifier;
    std::string guid;
    std::vector<VariableInfo> variables;
    int variable_count = 0;
    std::vector<std::string> log_categories;
    int log_category_count = 0;
    core::RobotTable robot;  // coordinates, channels, joints, end effectors
};

// The model identifier this binary was compiled for (Plant, Controller, ...): its file name.
const char* model_identifier();

// The directory of a resource location URI (file:///a/b%20c/ -> /a/b c); throws std::runtime_error.
std::string resource_directory(const char* location);

// Read <resources>/native/variables.txt and robot.txt; throws std::runtime_error (the message
// names the file, the line and the reason).
std::shared_ptr<const ModelInfo> load_model_info(const std::string& resources);

}  // namespace native
