// Binds one FMU's generated variable table (gen/<Model>/model_variables.hpp, written by
// native/generate.py from the pythonfmu twin) to the FMI layer.
#include "model_variables.hpp"

namespace native {

const ModelInfo& model_info() {
    static const ModelInfo info = {generated::kModelIdentifier, generated::kGuid, generated::kJoints,
                                   generated::kVariables, generated::kVariableCount, generated::kLogCategories,
                                   generated::kLogCategoryCount};
    return info;
}

}  // namespace native
