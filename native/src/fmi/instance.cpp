#include "fmi/instance.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/pyfloat.hpp"
#include "core/robot.hpp"

namespace native {

namespace {
constexpr double kTimeEps = 1e-9;  // relative tolerance on communication points (slave.TIME_EPS)
// the names of the standard's state machine, as the twins' messages write them
const char* const kStateNames[] = {"startAndEnd", "instantiated", "initializationMode", "stepComplete",
                                   "stepInProgress", "stepFailed", "stepCanceled", "terminated",
                                   "error", "fatal"};
}  // namespace

const char* state_name(unsigned state) {
    for (int i = 0; i < 10; ++i)
        if (state == (1u << i)) return kStateNames[i];
    return "?";
}

std::string state_names(unsigned mask) {
    std::string out;
    for (int i = 0; i < 10; ++i)
        if (mask & (1u << i)) out += (out.empty() ? "" : ", ") + std::string(kStateNames[i]);
    return out;
}

Instance::Instance(std::shared_ptr<const ModelInfo> info_, std::string name_, const fmi2CallbackFunctions& callbacks,
                   bool logging_on)
    : info_owner_(std::move(info_)), info(*info_owner_), name(std::move(name_)), callbacks_(callbacks), logging_on_(logging_on),
      categories_(logging_on ? ~0u : 0u) {
    fmi2ValueReference top = 0;
    for (int i = 0; i < info.variable_count; ++i) top = std::max(top, info.variables[i].vr);
    by_vr_.assign(top + 1, nullptr);
    for (int i = 0; i < info.variable_count; ++i) {
        const VariableInfo& v = info.variables[i];
        by_vr_[v.vr] = &v;
        if (v.causality == Causality::Input && v.type == Type::Real) inputs_.push_back(v.vr);
        if (v.causality == Causality::Output && v.type == Type::Real) outputs_.push_back(v.vr);
        if (v.causality == Causality::Parameter) parameters_.push_back(v.vr);
    }
    reset();
}

Instance::~Instance() {
    for (Snapshot* s : snapshots_) delete s;
}

fmi2ValueReference Instance::vr(const std::string& n, Type type) const {
    for (int i = 0; i < info.variable_count; ++i)
        if (n == info.variables[i].name && info.variables[i].type == type) return info.variables[i].vr;
    throw std::logic_error(std::string(info.model_identifier) + " has no variable " + n +
                           " (the block and the model description disagree)");
}

bool Instance::has(const std::string& n) const {
    for (int i = 0; i < info.variable_count; ++i)
        if (n == info.variables[i].name) return true;
    return false;
}

std::vector<fmi2ValueReference> Instance::group(const std::string& prefix, const std::vector<std::string>& names) const {
    std::vector<fmi2ValueReference> out;
    for (const std::string& n : names) out.push_back(vr(prefix + "." + n));
    return out;
}

void Instance::reset() {
    const size_t n = by_vr_.size();
    reals.assign(n, 0.0);
    booleans.assign(n, 0);
    strings.assign(n, std::string());
    for (int i = 0; i < info.variable_count; ++i) {
        const VariableInfo& v = info.variables[i];
        reals[v.vr] = v.start_real;
        booleans[v.vr] = v.start_boolean;
        if (v.has_start_string) strings[v.vr] = v.start_string;
    }
    state = Instantiated;
    time = 0;
    has_stop = false;
    stop = 0;
    clock_base = clock_step = 0;
    clock_count = 0;
    initialized = false;
    dirty = true;
    derived_stale = true;
    bad_outputs.clear();
    model.reset();
    model = create_model(*this);
}

double Instance::next_time(double t, double h) {
    if (h != clock_step || t != clock_base + static_cast<double>(clock_count) * h) {
        clock_base = t;
        clock_step = h;
        clock_count = 0;
    }
    ++clock_count;
    return clock_base + static_cast<double>(clock_count) * h;
}

// -- logging ------------------------------------------------------------------------------------
void Instance::log(fmi2Status status, const std::string& message) const {
    if (!callbacks_.logger || !logging_on_) return;
    static const char* const by_status[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                            "logStatusFatal", "logAll"};
    const char* category = by_status[status >= 0 && status <= 5 ? status : 0];
    for (int i = 0; i < info.log_category_count; ++i) {
        if (info.log_categories[i] == category) {
            if (!(categories_ & (1u << i))) return;
            break;
        }
    }
    // The logger is printf-like. Hosts differ: some format (fmpy's proxy), some print the format
    // string as it is; the text with '%' doubled reads right in both.
    std::string text;
    for (char ch : name + ": " + message) {
        text += ch;
        if (ch == '%') text += '%';
    }
    callbacks_.logger(callbacks_.componentEnvironment, name.c_str(), status, category, text.c_str());
}

bool Instance::set_debug_logging(bool on, size_t n, const fmi2String categories[]) {
    if (!on) {
        logging_on_ = false;
        categories_ = 0;
        return true;
    }
    unsigned mask = 0;
    if (n == 0) {
        mask = ~0u;
    } else {
        for (size_t k = 0; k < n; ++k) {
            const char* c = categories ? categories[k] : nullptr;
            int found = -1;
            for (int i = 0; c && i < info.log_category_count; ++i)
                if (info.log_categories[i] == c) found = i;
            if (found < 0) {
                log(fmi2Error, std::string("fmi2SetDebugLogging: unknown log category ") +
                                   (c ? "'" + std::string(c) + "'" : "NULL") + "; the categories are those of "
                                   "LogCategories in modelDescription.xml");
                return false;
            }
            mask |= std::strcmp(c, "logAll") == 0 ? ~0u : (1u << found);
        }
    }
    logging_on_ = true;
    categories_ = mask;
    return true;
}

// -- outputs -------------------------------------------------------------------------------------
void Instance::check_finite(const std::vector<fmi2ValueReference>& vrs, const char* what) const {
    for (fmi2ValueReference v : vrs) {
        if (!std::isfinite(reals[v])) {
            if (model->is_derived(v)) continue;
            throw StepError(std::string(what) + by_vr_[v]->name + " = " + core::py_repr(reals[v]) + " is not finite");
        }
    }
}

void Instance::initial_outputs() {
    derived_stale = true;
    try {
        model->configure();
        model->compute_outputs();
    } catch (const std::exception& exc) {
        log(fmi2Warning, std::string("outputs not computable yet in Initialization Mode: ") + exc.what());
    }
}

void Instance::refresh_outputs() {
    if (!(dirty && model->feedthrough() && initialized)) return;
    dirty = false;
    try {
        model->compute_outputs();
        check_finite(outputs_, "");
        bad_outputs.clear();
    } catch (const std::exception& exc) {
        bad_outputs = "outputs at t = " + core::py_repr(time) + " are invalid: " + exc.what();
        log(fmi2Warning, bad_outputs);
    }
}

void Instance::refresh_derived() {
    if (!derived_stale || !(initialized || state == InitializationMode)) return;
    try {
        model->compute_derived();
        derived_stale = false;
    } catch (const std::exception& exc) {
        log(fmi2Warning, "diagnostics at t = " + core::py_repr(time) + " are invalid: " + exc.what());
    }
}

fmi2Status Instance::exit_initialization() {
    try {
        model->configure();
        model->compute_outputs();
    } catch (const std::exception& exc) {
        log(fmi2Error, std::string("invalid parameter: ") + exc.what());
        state = Error;
        return fmi2Error;
    }
    initialized = true;
    dirty = false;
    derived_stale = true;
    state = StepComplete;
    return fmi2OK;
}

// doStep (slave.do_step): argument checks, input checks, transactional advance, new outputs.
fmi2Status Instance::do_step(double t, double h) {
    try {  // a refused request changes nothing, not even the state (slave._check_step)
        if (!bad_outputs.empty()) throw StepError(bad_outputs);
        if (!(std::isfinite(h) && h > 0))
            throw StepError("communicationStepSize = " + core::py_repr(h) + ": must be a finite number > 0 s");
        const double tol = kTimeEps * std::fmax(1.0, std::fabs(time));
        // slave.STEP_SHARE: within a millionth of the step, never below a few rounding units
        const double point_tol = std::fmax(4 * 2.220446049250313e-16 * std::fabs(time), std::fmin(tol, 1e-6 * h));
        if (!(std::fabs(t - time) <= point_tol))
            throw StepError("currentCommunicationPoint = " + core::py_repr(t) + " s, expected " + core::py_repr(time) +
                            " s (the end of the previous step)");
        if (has_stop && t + h > stop + tol)
            throw StepError("step to " + core::py_repr(t + h) + " s passes the stop time " + core::py_repr(stop) + " s");
    } catch (const StepError& exc) {
        log(fmi2Discard, "doStep at t = " + core::py_repr(t) + ": " + exc.what());
        return fmi2Discard;
    }
    try {
        check_finite(inputs_, "input ");
        model->advance(t, h);
        time = next_time(t, h);
        derived_stale = true;
        if (model->feedthrough()) {
            dirty = true;  // outputs wait for the inputs of the new instant
        } else {
            model->compute_outputs();
            check_finite(outputs_, "");
        }
        return fmi2OK;
    } catch (const StepError& exc) {
        log(fmi2Discard, "doStep at t = " + core::py_repr(t) + ": " + exc.what());
    } catch (const std::exception& exc) {  // never let an exception reach the host
        log(fmi2Discard, "doStep at t = " + core::py_repr(t) + " failed: " + exc.what());
    }
    // the state is as before the step (transactional), but FMI 2.0 allows only get, terminate,
    // reset or fmi2SetFMUstate after a discarded step
    state = StepFailed;
    return fmi2Discard;
}

// -- FMU state ---------------------------------------------------------------------------------
Snapshot* Instance::save() {
    std::unique_ptr<Snapshot> s(new Snapshot);
    static_cast<StepState&>(*s) = *this;
    s->internal = model->internal_state();
    return adopt(std::move(s));
}

void Instance::restore(const Snapshot& s) {
    // Validate everything first, then apply, atomically: a state whose bytes were edited (its
    // checksum recomputed) must not be trusted, and a refused restore changes nothing.
    const unsigned stepping = StepComplete | StepFailed | Terminated;
    if (state_name(s.state)[0] == '?' || s.state == StartAndEnd || s.state == Fatal)
        throw std::runtime_error(std::string("the FMU state holds no restorable model state (") +
                                 state_name(s.state) + ")");
    if ((s.state & stepping) && !s.initialized)
        throw std::runtime_error(std::string("the FMU state is ") + state_name(s.state) +
                                 " but not initialized: inconsistent, refused");
    if (s.reals.size() != reals.size() || s.booleans.size() != booleans.size() ||
        s.strings.size() != strings.size())
        throw std::runtime_error("the FMU state has the wrong number of variables for this instance");
    if (!std::isfinite(s.time) || !std::isfinite(s.clock_base) || !std::isfinite(s.clock_step))
        throw std::runtime_error("the FMU state holds a non-finite time");
    const StepState before = *this;
    const std::vector<double> internal_before = model->internal_state();
    static_cast<StepState&>(*this) = s;
    try {
        if (initialized || s.state == InitializationMode) model->configure();
        model->restore_internal_state(s.internal);
    } catch (...) {
        static_cast<StepState&>(*this) = before;
        try {
            if (initialized || state == InitializationMode) model->configure();
            model->restore_internal_state(internal_before);
        } catch (...) {  // the state before was valid: nothing else to do than report the first
        }
        derived_stale = true;
        throw;
    }
    derived_stale = true;
}

Snapshot* Instance::adopt(std::unique_ptr<Snapshot> s) {
    Snapshot* raw = s.release();
    snapshots_.insert(raw);
    return raw;
}

void Instance::release(Snapshot* s) {
    snapshots_.erase(s);
    delete s;
}

// Serialized state: magic, GUID, then the fields (doubles as their 8 bytes: bit-exact), then an
// FNV-1a checksum of everything before it.
namespace {
const char kMagic[8] = {'S', 'R', 'F', 'M', 'U', 'S', 'T', '1'};

struct Writer {
    std::vector<char> out;
    void raw(const void* p, size_t n) { out.insert(out.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n); }
    void u64(std::uint64_t v) { raw(&v, 8); }
    void f64(double v) { raw(&v, 8); }
    void str(const std::string& s) { u64(s.size()); raw(s.data(), s.size()); }
};

struct Reader {
    const char* p;
    size_t left;
    bool ok = true;
    bool raw(void* dst, size_t n) {
        if (!ok || n > left) return ok = false;
        std::memcpy(dst, p, n);
        p += n;
        left -= n;
        return true;
    }
    std::uint64_t u64() { std::uint64_t v = 0; raw(&v, 8); return v; }
    double f64() { double v = 0; raw(&v, 8); return v; }
    std::string str() {
        std::uint64_t n = u64();
        if (!ok || n > left) { ok = false; return {}; }
        std::string s(p, n);
        p += n;
        left -= n;
        return s;
    }
};

std::uint64_t fnv1a(const char* p, size_t n) {
    std::uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(p[i])) * 1099511628211ull;
    return h;
}
}  // namespace

std::vector<char> Instance::serialize(const Snapshot& s) const {
    Writer w;
    w.raw(kMagic, 8);
    w.str(info.guid);
    w.u64(s.state);
    w.u64(s.reals.size());
    for (double v : s.reals) w.f64(v);
    for (char b : s.booleans) w.u64(static_cast<unsigned char>(b));
    for (const std::string& str : s.strings) w.str(str);
    w.f64(s.time);
    w.f64(s.clock_base);
    w.f64(s.clock_step);
    w.u64(s.clock_count);
    w.u64(s.has_stop);
    w.f64(s.stop);
    w.u64(s.initialized);
    w.u64(s.dirty);
    w.str(s.bad_outputs);
    w.u64(s.internal.size());
    for (double v : s.internal) w.f64(v);
    w.u64(fnv1a(w.out.data(), w.out.size()));
    return w.out;
}

std::unique_ptr<Snapshot> Instance::deserialize(const char* bytes, size_t size, std::string& why) const {
    if (!bytes || size < 16 || std::memcmp(bytes, kMagic, 8) != 0) {
        why = "not a serialized state of a native space-robot FMU";
        return nullptr;
    }
    std::uint64_t sum = 0;
    std::memcpy(&sum, bytes + size - 8, 8);
    if (sum != fnv1a(bytes, size - 8)) {
        why = "the serialized state is damaged (checksum mismatch)";
        return nullptr;
    }
    Reader r{bytes + 8, size - 16};
    std::unique_ptr<Snapshot> s(new Snapshot);
    if (r.str() != info.guid) {
        why = std::string("the serialized state is not one of ") + info.model_identifier + " " + info.guid;
        return nullptr;
    }
    s->state = static_cast<unsigned>(r.u64());
    const std::uint64_t n = r.u64();
    if (!r.ok || n != reals.size()) {
        why = "the serialized state has the wrong number of variables";
        return nullptr;
    }
    s->reals.resize(n);
    for (auto& v : s->reals) v = r.f64();
    s->booleans.resize(n);
    for (auto& b : s->booleans) b = static_cast<char>(r.u64() != 0);
    s->strings.resize(n);
    for (auto& str : s->strings) str = r.str();
    s->time = r.f64();
    s->clock_base = r.f64();
    s->clock_step = r.f64();
    s->clock_count = r.u64();
    s->has_stop = r.u64() != 0;
    s->stop = r.f64();
    s->initialized = r.u64() != 0;
    s->dirty = r.u64() != 0;
    s->bad_outputs = r.str();
    const std::uint64_t m = r.u64();
    if (!r.ok || m > r.left / 8) {
        why = "the serialized state is truncated";
        return nullptr;
    }
    s->internal.resize(m);
    for (auto& v : s->internal) v = r.f64();
    if (!r.ok || r.left != 0 || state_name(s->state)[0] == '?') {
        why = "the serialized state is truncated or malformed";
        return nullptr;
    }
    return s;
}

}  // namespace native
