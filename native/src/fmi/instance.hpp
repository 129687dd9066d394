// Our small FMI 2.0 co-simulation layer: one instance's values, life cycle and logging.
//
// The life cycle is one explicit ModelState, checked on entry of every fmi2 function against
// the FMI 2.0 state table (fmi2_functions.cpp, as Reference-FMUs do it). A block (plant.cpp, ...)
// only implements `Model`: configure (parameters -> core objects), compute_outputs, advance;
// the checks of doStep, the transactional step, the FMU state and the status mapping are here,
// with the rules of fmus/common/slave.py.
#pragma once

#include <cstdint>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "fmi2/fmi2Functions.h"
#include "fmi/variables.hpp"

namespace native {

// FMI 2.0 co-simulation states (bit mask, to test against the allowed states of a function).
enum ModelState : unsigned {
    StartAndEnd = 1u << 0,
    Instantiated = 1u << 1,
    InitializationMode = 1u << 2,
    StepComplete = 1u << 3,
    StepInProgress = 1u << 4,  // never entered: doStep is synchronous
    StepFailed = 1u << 5,
    StepCanceled = 1u << 6,  // never entered
    Terminated = 1u << 7,
    Error = 1u << 8,
    Fatal = 1u << 9,
};
const char* state_name(unsigned state);
std::string state_names(unsigned mask);

// A doStep request or input the FMU refuses (-> fmi2Discard); the message names the variable.
class StepError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class Instance;

// One block's equations behind the FMI layer.
class Model {
public:
    explicit Model(Instance& fmu) : fmu_(fmu) {}
    virtual ~Model() = default;
    // outputs depend on inputs of the same instant (they wait for the inputs of a new instant)
    virtual bool feedthrough() const { return false; }
    // parameters -> core objects; throws core::ParameterError. `initialized` as in slave.py.
    virtual void configure() = 0;
    virtual void compute_outputs() = 0;
    // outputs computed only when a host reads them (the Plant's diagnostics)
    virtual bool is_derived(fmi2ValueReference) const { return false; }
    virtual void compute_derived() {}
    // advance the internal state from t to t + h; throws StepError, commits only on success
    virtual void advance(double t, double h) = 0;
    // internal state beyond the variables (integrator state, error integral)
    virtual std::vector<double> internal_state() const { return {}; }
    virtual void restore_internal_state(const std::vector<double>& s) {  // a block without one
        if (!s.empty()) throw std::runtime_error("the FMU state holds an internal state this block does not have");
    }

protected:
    Instance& fmu_;
};

// Defined once per FMU: the block (models/<block>.cpp).
std::unique_ptr<Model> create_model(Instance& fmu);

// What an instance holds besides its model's internal state: everything a step reads or writes,
// declared once, so that an FMU state (Snapshot) saves and restores it whole.
struct StepState {
    unsigned state = Instantiated;

    // -- values (by value reference) ---------------------------------------------------------
    std::vector<double> reals;
    std::vector<char> booleans;
    std::vector<std::string> strings;

    // -- time --------------------------------------------------------------------------------
    double time = 0;
    bool has_stop = false;
    double stop = 0;
    double clock_base = 0, clock_step = 0;
    std::uint64_t clock_count = 0;

    bool initialized = false;
    bool dirty = true;          // inputs changed since the outputs were computed
    std::string bad_outputs;    // why the last outputs are invalid (doStep refuses), or empty
};

// A saved FMU state (fmi2GetFMUstate): the instance's StepState and its model's internal state.
struct Snapshot : StepState {
    std::vector<double> internal;
};

class Instance : public StepState {
public:
    Instance(std::shared_ptr<const ModelInfo> info, std::string name, const fmi2CallbackFunctions& callbacks,
             bool logging_on);
    ~Instance();

private:
    std::shared_ptr<const ModelInfo> info_owner_;  // read from resources/native/ at fmi2Instantiate

public:
    const ModelInfo& info;
    const std::string name;

    // -- values (by value reference: StepState::reals, booleans, strings) --------------------
    const VariableInfo* variable(fmi2ValueReference vr) const {
        return vr < by_vr_.size() ? by_vr_[vr] : nullptr;
    }
    // value reference of a name; throws std::logic_error if the FMU has no such variable
    fmi2ValueReference vr(const std::string& name, Type type = Type::Real) const;
    bool has(const std::string& name) const;
    double real(const std::string& name) const { return reals[vr(name)]; }
    // value references of prefix.<names> in declaration order (e.g. "q" -> q.x ... q.thn)
    std::vector<fmi2ValueReference> group(const std::string& prefix, const std::vector<std::string>& names) const;
    const std::vector<fmi2ValueReference>& inputs() const { return inputs_; }
    const std::vector<fmi2ValueReference>& outputs() const { return outputs_; }
    // parameters in declaration order (Real, Boolean, String)
    const std::vector<fmi2ValueReference>& parameters() const { return parameters_; }

    // -- time (StepState::time, stop, clock_*) ------------------------------------------------
    double next_time(double t, double h);  // base + n h while h stays the same (slave._next_time)

    bool derived_stale = true;  // the derived outputs are not those of the current state
    std::unique_ptr<Model> model;

    // -- logging -----------------------------------------------------------------------------
    // Send a message through the host's logger if its category (logStatus<Status>, logAll for
    // fmi2OK) is enabled; the text starts with the instance name, as the twins' messages do.
    void log(fmi2Status status, const std::string& message) const;
    bool set_debug_logging(bool on, size_t n, const fmi2String categories[]);
    bool logging_on() const { return logging_on_; }

    // -- life cycle helpers (fmi2_functions.cpp) ---------------------------------------------
    void reset();                 // start values, Instantiated
    void initial_outputs();       // outputs in Initialization Mode from the values set so far
    void refresh_outputs();       // feedthrough outputs after new inputs (get_real in slave.py)
    void refresh_derived();
    fmi2Status exit_initialization();
    fmi2Status do_step(double t, double h);

    // -- FMU states: only pointers this instance handed out are ever dereferenced ----------------
    Snapshot* save() ;
    void restore(const Snapshot& s);
    bool owns(const Snapshot* s) const { return snapshots_.count(const_cast<Snapshot*>(s)) != 0; }
    Snapshot* adopt(std::unique_ptr<Snapshot> s);
    void release(Snapshot* s);
    std::vector<char> serialize(const Snapshot& s) const;
    std::unique_ptr<Snapshot> deserialize(const char* bytes, size_t size, std::string& why) const;

private:
    fmi2CallbackFunctions callbacks_;
    bool logging_on_;
    unsigned categories_;  // bit per entry of info.log_categories
    std::vector<const VariableInfo*> by_vr_;
    std::vector<fmi2ValueReference> inputs_, outputs_, parameters_;
    std::set<Snapshot*> snapshots_;
    void check_finite(const std::vector<fmi2ValueReference>& vrs, const char* what) const;
};

}  // namespace native
