// The exported FMI 2.0 co-simulation functions. Every function that takes an instance:
//   1. looks the pointer up among the live instances of this library (a pointer never handed
//      out, or already freed, is refused with fmi2Error and a line on stderr: there is no
//      logger to use) -- it is never dereferenced;
//   2. checks the instance's ModelState against the states the FMI 2.0 state table allows for
//      the function (illegal call sequence -> fmi2Error and a logged message; the call has no
//      effect and the state is unchanged);
//   3. runs inside a try block: no C++ exception ever reaches the host.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <new>
#include <set>
#include <string>

#include "core/pyfloat.hpp"
#include "fmi/instance.hpp"

using native::Instance;
using native::Snapshot;
using namespace native;  // the ModelState bits

namespace {

// States in which the standard allows each function (FMI 2.0.4, section 4.2.4).
constexpr unsigned kAlive = Instantiated | InitializationMode | StepComplete | StepInProgress | StepFailed |
                            StepCanceled | Terminated | Error;
constexpr unsigned kFree = Instantiated | InitializationMode | StepComplete | StepFailed | StepCanceled | Terminated |
                           Error;  // also fmi2Reset and the FMU-state functions
constexpr unsigned kGet = InitializationMode | StepComplete | StepFailed | StepCanceled | Terminated | Error;
constexpr unsigned kSet = Instantiated | InitializationMode | StepComplete;
constexpr unsigned kStatus = StepComplete | StepInProgress | StepFailed | Terminated;

std::mutex g_mutex;
std::set<const void*> g_instances;

Instance* lookup(fmi2Component c, const char* function) {
    {
        std::lock_guard<std::mutex> lock(g_mutex);
        if (c && g_instances.count(c)) return static_cast<Instance*>(c);
    }
    std::fprintf(stderr, "%s: %s(%p): not an instance of this FMU (never instantiated, or already freed); "
                 "returns fmi2Error\n", native::model_identifier(), function, c);
    return nullptr;
}

// Refused with the twins' wording: getters and setters are the families fmi2Get / fmi2Set.
bool allowed(Instance* s, unsigned mask, const char* function) {
    if (s->state & mask) return true;
    const std::string f(function);
    std::string family = f;
    if (f.rfind("fmi2Get", 0) == 0 && f.find("FMUstate") == std::string::npos && f.find("Status") == std::string::npos)
        family = "fmi2Get";
    if (f.rfind("fmi2Set", 0) == 0 && f != "fmi2SetupExperiment" && f != "fmi2SetDebugLogging" &&
        f != "fmi2SetFMUstate")
        family = "fmi2Set";
    s->log(fmi2Error, (family == f ? "" : f + ": ") + family + " is not allowed in state " + state_name(s->state) +
                          " (FMI 2.0 allows it in: " + state_names(mask) + ")");
    return false;
}

#define BEGIN(FUNCTION, MASK)                          \
    Instance* S = lookup(c, FUNCTION);                 \
    if (!S) return fmi2Error;                          \
    if (!allowed(S, MASK, FUNCTION)) return fmi2Error; \
    try {
#define END(FUNCTION)                                                                \
    }                                                                                \
    catch (const std::bad_alloc&) {                                                  \
        S->log(fmi2Fatal, std::string(FUNCTION) + ": out of memory");                \
        S->state = Fatal;                                                            \
        return fmi2Fatal;                                                            \
    }                                                                                \
    catch (const std::exception& exc) {                                              \
        S->log(fmi2Error, std::string(FUNCTION) + ": internal error: " + exc.what()); \
        return fmi2Error;                                                            \
    }

bool null_arguments(Instance* S, const char* function, size_t nvr, const void* vr, const void* value) {
    if (nvr > 0 && (!vr || !value)) {
        S->log(fmi2Error, std::string(function) + ": vr[] and value[] must not be NULL when nvr > 0");
        return true;
    }
    return false;
}

// Refuse the whole batch before changing anything if one value reference is not settable now.
bool settable(Instance* S, const char* function, const fmi2ValueReference vr[], size_t nvr, native::Type type) {
    for (size_t i = 0; i < nvr; ++i) {
        const native::VariableInfo* v = S->variable(vr[i]);
        static const char* const type_names[] = {"Real", "Integer", "Boolean", "String"};
        if (!v || v->type != type) {
            S->log(fmi2Error, std::string(function) + ": value reference " + std::to_string(vr[i]) + " is not a " +
                                  type_names[static_cast<int>(type)] + " variable of " +
                                  native::model_identifier());
            return false;
        }
        if (v->causality == native::Causality::Input) continue;
        if (v->causality != native::Causality::Parameter) {
            S->log(fmi2Error, std::string(function) + ": " + v->name + ": outputs cannot be set (only inputs and "
                                  "parameters)");
            return false;
        }
        if (S->state == StepComplete && v->variability != native::Variability::Tunable) {
            S->log(fmi2Error, std::string(function) + ": " + v->name +
                                  ": fixed parameters cannot change after initialization (nothing was set)");
            return false;
        }
    }
    return true;
}

bool gettable(Instance* S, const char* function, const fmi2ValueReference vr[], size_t nvr, native::Type type) {
    for (size_t i = 0; i < nvr; ++i) {
        const native::VariableInfo* v = S->variable(vr[i]);
        if (!v || v->type != type) {
            static const char* const type_names[] = {"Real", "Integer", "Boolean", "String"};
            S->log(fmi2Error, std::string(function) + ": value reference " + std::to_string(vr[i]) + " is not a " +
                                  type_names[static_cast<int>(type)] + " variable of " +
                                  native::model_identifier());
            return false;
        }
    }
    return true;
}

// Outputs as InitialUnknowns and feedthrough promise them, before any getter returns values.
void update_outputs(Instance* S, const fmi2ValueReference vr[], size_t nvr) {
    if (S->state == InitializationMode) S->initial_outputs();
    else S->refresh_outputs();
    for (size_t i = 0; i < nvr; ++i) {
        if (S->model->is_derived(vr[i])) {
            S->refresh_derived();
            break;
        }
    }
}

fmi2Status unsupported(fmi2Component c, const char* function, const char* why) {
    Instance* S = lookup(c, function);
    if (!S) return fmi2Error;
    S->log(fmi2Error, std::string(function) + ": " + why);
    return fmi2Error;
}

}  // namespace

extern "C" {

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    fmi2CallbackFunctions callbacks{};
    if (functions) callbacks = *functions;
    auto refuse = [&](const std::string& why) -> fmi2Component {
        if (callbacks.logger)
            callbacks.logger(callbacks.componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                             "logStatusError", why.find('%') == std::string::npos ? why.c_str() : "%s", why.c_str());
        else
            std::fprintf(stderr, "%s\n", why.c_str());
        return nullptr;
    };
    const std::string who = std::string(native::model_identifier()) + ": fmi2Instantiate: ";
    if (!functions) return refuse(who + "functions (the callbacks) must not be NULL");
    if (!instanceName || !*instanceName) return refuse(who + "instanceName must be a non-empty string");
    if (fmuType != fmi2CoSimulation) return refuse(who + "this FMU supports Co-Simulation only");
    std::shared_ptr<const native::ModelInfo> info;
    try {  // the variables, the GUID and the robot: data in resources/native/
        info = native::load_model_info(native::resource_directory(fmuResourceLocation));
    } catch (const std::exception& exc) {
        return refuse(who + exc.what());
    }
    if (!fmuGUID || info->guid != fmuGUID)
        return refuse(who + "fmuGUID " + (fmuGUID ? fmuGUID : "NULL") + " is not this FMU's GUID " + info->guid);
    try {
        Instance* s = new Instance(info, instanceName, callbacks, loggingOn != fmi2False);
        std::lock_guard<std::mutex> lock(g_mutex);
        g_instances.insert(s);
        return s;
    } catch (const std::exception& exc) {
        return refuse(who + exc.what());
    }
}

void fmi2FreeInstance(fmi2Component c) {
    Instance* S = lookup(c, "fmi2FreeInstance");
    if (!S) return;
    {
        std::lock_guard<std::mutex> lock(g_mutex);
        g_instances.erase(c);
    }
    delete S;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", kAlive)
    return S->set_debug_logging(loggingOn != fmi2False, nCategories, categories) ? fmi2OK : fmi2Error;
    END("fmi2SetDebugLogging")
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;  // fixed-step RK4: no tolerance
    BEGIN("fmi2SetupExperiment", Instantiated)
    if (!std::isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        S->log(fmi2Error, "fmi2SetupExperiment: startTime = " + std::to_string(startTime) + ", stopTime = " +
                              std::to_string(stopTime) + ": need a finite start and stop >= start");
        return fmi2Error;
    }
    S->time = startTime;
    S->has_stop = stopTimeDefined != fmi2False;
    S->stop = S->has_stop ? stopTime : 0.0;
    return fmi2OK;
    END("fmi2SetupExperiment")
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", Instantiated)
    S->state = InitializationMode;
    return fmi2OK;
    END("fmi2EnterInitializationMode")
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", InitializationMode)
    return S->exit_initialization();
    END("fmi2ExitInitializationMode")
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", StepComplete | StepFailed)
    S->state = Terminated;
    return fmi2OK;
    END("fmi2Terminate")
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", kFree)
    S->reset();
    return fmi2OK;
    END("fmi2Reset")
}

// -- getters and setters -------------------------------------------------------------------------
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN("fmi2GetReal", kGet)
    if (null_arguments(S, "fmi2GetReal", nvr, vr, value)) return fmi2Error;
    if (!gettable(S, "fmi2GetReal", vr, nvr, native::Type::Real)) return fmi2Error;
    update_outputs(S, vr, nvr);
    for (size_t i = 0; i < nvr; ++i) value[i] = S->reals[vr[i]];
    for (size_t i = 0; i < nvr; ++i)  // a diagnostic that is not finite is never returned as fmi2OK
        if (S->model->is_derived(vr[i]) && !std::isfinite(value[i])) {
            S->log(fmi2Error, std::string("fmi2GetReal: ") + S->variable(vr[i])->name + " = " +
                                  core::py_repr(value[i]) + " at t = " + core::py_repr(S->time) + " is not finite");
            return fmi2Error;
        }
    return S->bad_outputs.empty() ? fmi2OK : fmi2Warning;
    END("fmi2GetReal")
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN("fmi2GetInteger", kGet)
    if (null_arguments(S, "fmi2GetInteger", nvr, vr, value)) return fmi2Error;
    if (!gettable(S, "fmi2GetInteger", vr, nvr, native::Type::Integer)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) value[i] = static_cast<fmi2Integer>(S->reals[vr[i]]);
    return fmi2OK;
    END("fmi2GetInteger")
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN("fmi2GetBoolean", kGet)
    if (null_arguments(S, "fmi2GetBoolean", nvr, vr, value)) return fmi2Error;
    if (!gettable(S, "fmi2GetBoolean", vr, nvr, native::Type::Boolean)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) value[i] = S->booleans[vr[i]] ? fmi2True : fmi2False;
    return fmi2OK;
    END("fmi2GetBoolean")
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN("fmi2GetString", kGet)
    if (null_arguments(S, "fmi2GetString", nvr, vr, value)) return fmi2Error;
    if (!gettable(S, "fmi2GetString", vr, nvr, native::Type::String)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) value[i] = S->strings[vr[i]].c_str();  // valid until the next call
    return fmi2OK;
    END("fmi2GetString")
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    BEGIN("fmi2SetReal", kSet)
    if (null_arguments(S, "fmi2SetReal", nvr, vr, value)) return fmi2Error;
    if (!settable(S, "fmi2SetReal", vr, nvr, native::Type::Real)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) S->reals[vr[i]] = value[i];
    if (nvr > 0) {
        S->dirty = true;
        S->bad_outputs.clear();
    }
    return fmi2OK;
    END("fmi2SetReal")
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN("fmi2SetInteger", kSet)
    if (null_arguments(S, "fmi2SetInteger", nvr, vr, value)) return fmi2Error;
    if (!settable(S, "fmi2SetInteger", vr, nvr, native::Type::Integer)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) S->reals[vr[i]] = value[i];
    return fmi2OK;
    END("fmi2SetInteger")
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN("fmi2SetBoolean", kSet)
    if (null_arguments(S, "fmi2SetBoolean", nvr, vr, value)) return fmi2Error;
    if (!settable(S, "fmi2SetBoolean", vr, nvr, native::Type::Boolean)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) S->booleans[vr[i]] = value[i] != fmi2False;
    if (nvr > 0) S->dirty = true;
    return fmi2OK;
    END("fmi2SetBoolean")
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN("fmi2SetString", kSet)
    if (null_arguments(S, "fmi2SetString", nvr, vr, value)) return fmi2Error;
    if (!settable(S, "fmi2SetString", vr, nvr, native::Type::String)) return fmi2Error;
    for (size_t i = 0; i < nvr; ++i) {
        if (!value[i]) {
            S->log(fmi2Error, "fmi2SetString: value[" + std::to_string(i) + "] must not be NULL");
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; ++i) S->strings[vr[i]] = value[i];
    if (nvr > 0) S->dirty = true;
    return fmi2OK;
    END("fmi2SetString")
}

// -- FMU state -------------------------------------------------------------------------------------
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    BEGIN("fmi2GetFMUstate", kFree)
    if (!FMUstate) {
        S->log(fmi2Error, "fmi2GetFMUstate: FMUstate must not be NULL");
        return fmi2Error;
    }
    Snapshot* given = static_cast<Snapshot*>(*FMUstate);
    if (given && S->owns(given)) {  // the standard lets the host pass a state to overwrite
        S->release(given);
    }
    *FMUstate = S->save();
    return fmi2OK;
    END("fmi2GetFMUstate")
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", kFree)
    Snapshot* s = static_cast<Snapshot*>(FMUstate);
    if (!s || !S->owns(s)) {
        S->log(fmi2Error, "fmi2SetFMUstate: not a live FMU state of this instance (NULL, freed, or "
                          "another instance's); nothing was changed");
        return fmi2Error;
    }
    try {
        S->restore(*s);
    } catch (const std::bad_alloc&) {
        throw;
    } catch (const std::exception& exc) {
        S->log(fmi2Error, std::string("fmi2SetFMUstate: ") + exc.what() + "; nothing was changed");
        return fmi2Error;
    }
    return fmi2OK;
    END("fmi2SetFMUstate")
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    BEGIN("fmi2FreeFMUstate", kFree)
    if (!FMUstate || !*FMUstate) return fmi2OK;  // freeing NULL is a no-op (standard)
    Snapshot* s = static_cast<Snapshot*>(*FMUstate);
    if (!S->owns(s)) {
        S->log(fmi2Error, "fmi2FreeFMUstate: not a live FMU state of this instance (already freed, or "
                          "another instance's)");
        return fmi2Error;
    }
    S->release(s);
    *FMUstate = nullptr;
    return fmi2OK;
    END("fmi2FreeFMUstate")
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
    BEGIN("fmi2SerializedFMUstateSize", kFree)
    Snapshot* s = static_cast<Snapshot*>(FMUstate);
    if (!s || !S->owns(s) || !size) {
        S->log(fmi2Error, "fmi2SerializedFMUstateSize: not a live FMU state of this instance, or size is NULL");
        return fmi2Error;
    }
    *size = S->serialize(*s).size();
    return fmi2OK;
    END("fmi2SerializedFMUstateSize")
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", kFree)
    Snapshot* s = static_cast<Snapshot*>(FMUstate);
    if (!s || !S->owns(s) || !serializedState) {
        S->log(fmi2Error, "fmi2SerializeFMUstate: not a live FMU state of this instance, or the buffer is NULL");
        return fmi2Error;
    }
    const std::vector<char> bytes = S->serialize(*s);
    if (size < bytes.size()) {
        S->log(fmi2Error, "fmi2SerializeFMUstate: the buffer holds " + std::to_string(size) + " bytes, the state needs " +
                              std::to_string(bytes.size()));
        return fmi2Error;
    }
    std::memcpy(serializedState, bytes.data(), bytes.size());
    return fmi2OK;
    END("fmi2SerializeFMUstate")
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", kFree)
    if (!FMUstate) {
        S->log(fmi2Error, "fmi2DeSerializeFMUstate: FMUstate must not be NULL");
        return fmi2Error;
    }
    std::string why;
    std::unique_ptr<Snapshot> s = S->deserialize(serializedState, size, why);
    if (!s) {
        S->log(fmi2Error, "fmi2DeSerializeFMUstate: " + why);
        return fmi2Error;
    }
    *FMUstate = S->adopt(std::move(s));
    return fmi2OK;
    END("fmi2DeSerializeFMUstate")
}

// -- co-simulation -----------------------------------------------------------------------------------
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", StepComplete)
    return S->do_step(currentCommunicationPoint, communicationStepSize);
    END("fmi2DoStep")
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN("fmi2CancelStep", StepInProgress)  // doStep never returns fmi2Pending: always illegal
    return fmi2Error;
    END("fmi2CancelStep")
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* value) {
    (void)s;
    (void)value;
    BEGIN("fmi2GetStatus", kStatus)
    S->log(fmi2Error, "fmi2GetStatus: no status of this kind (doStep never returns fmi2Pending)");
    return fmi2Error;
    END("fmi2GetStatus")
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* value) {
    BEGIN("fmi2GetRealStatus", kStatus)
    if (s != fmi2LastSuccessfulTime || !value) {
        S->log(fmi2Error, "fmi2GetRealStatus: only fmi2LastSuccessfulTime, with a non-NULL value");
        return fmi2Error;
    }
    *value = S->time;
    return fmi2OK;
    END("fmi2GetRealStatus")
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* value) {
    (void)s;
    (void)value;
    BEGIN("fmi2GetIntegerStatus", kStatus)
    S->log(fmi2Error, "fmi2GetIntegerStatus: this FMU has no integer status");
    return fmi2Error;
    END("fmi2GetIntegerStatus")
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* value) {
    BEGIN("fmi2GetBooleanStatus", kStatus)
    if (s != fmi2Terminated || !value) {
        S->log(fmi2Error, "fmi2GetBooleanStatus: only fmi2Terminated, with a non-NULL value");
        return fmi2Error;
    }
    *value = S->state == StepFailed ? fmi2True : fmi2False;  // after a refused step
    return fmi2OK;
    END("fmi2GetBooleanStatus")
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* value) {
    (void)s;
    (void)value;
    BEGIN("fmi2GetStringStatus", kStatus)
    S->log(fmi2Error, "fmi2GetStringStatus: no status of this kind (doStep never returns fmi2Pending)");
    return fmi2Error;
    END("fmi2GetStringStatus")
}

// -- not provided (the capability flags say so) -----------------------------------------------------
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]) {
    return unsupported(c, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                       const fmi2Real[]) {
    return unsupported(c, "fmi2SetRealInputDerivatives", "not provided (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t, const fmi2Integer[],
                                        fmi2Real[]) {
    return unsupported(c, "fmi2GetRealOutputDerivatives", "not provided (maxOutputDerivativeOrder = 0)");
}

}  // extern "C"
