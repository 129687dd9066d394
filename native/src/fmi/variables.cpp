// Reading an FMU's variable table (resources/native/variables.txt, native/generate.py):
//
//   native-variables 1
//   model <identifier>
//   guid <guid>
//   log-category <name>                                  (in order)
//   variable <vr> <Type> <causality> <variability> <start> <name>
//
// <start>: "-" (none); Real: the %016x of its IEEE bits; Integer: decimal; Boolean: 0 or 1;
// String: "s:" and the hex of its UTF-8 bytes. Numbers as bits: exact and locale-free.
#include "fmi/variables.hpp"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace native {
namespace {

[[noreturn]] void fail(const std::string& where, const std::string& why) { throw std::runtime_error(where + ": " + why); }

template <typename E>
E parse_enum(const std::string& word, const char* const* names, int n, const std::string& where) {
    for (int i = 0; i < n; ++i)
        if (word == names[i]) return static_cast<E>(i);
    fail(where, "'" + word + "' is not a known value");
}

int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw std::runtime_error(path + ": cannot be read (the FMU's resources/native/ is incomplete)");
    std::ostringstream text;
    text << f.rdbuf();
    return text.str();
}

}  // namespace

std::string resource_directory(const char* location) {
    if (!location || !*location)
        throw std::runtime_error("fmuResourceLocation is empty: the native FMU reads its variables and its "
                                 "robot from resources/native/");
    std::string s(location);
    if (s.rfind("file://localhost/", 0) == 0)
        s = s.substr(16);
    else if (s.rfind("file:///", 0) == 0)
        s = s.substr(7);
    else if (s.rfind("file:/", 0) == 0)
        s = s.substr(5);
    else
        throw std::runtime_error("fmuResourceLocation " + std::string(location) + " is not a file: URI");
    std::string out;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() + 0 && hex_digit(s[i + 1]) >= 0 && hex_digit(s[i + 2]) >= 0) {
            out += static_cast<char>(16 * hex_digit(s[i + 1]) + hex_digit(s[i + 2]));
            i += 2;
        } else {
            out += s[i];
        }
    }
#ifdef _WIN32
    if (out.size() > 2 && out[0] == '/' && out[2] == ':') out = out.substr(1);  // /C:/x -> C:/x
#endif
    while (out.size() > 1 && out.back() == '/') out.pop_back();
    return out;
}

std::shared_ptr<const ModelInfo> load_model_info(const std::string& resources) {
    static const char* const types[] = {"Real", "Integer", "Boolean", "String"};
    static const char* const causalities[] = {"parameter", "calculatedParameter", "input", "output", "local",
                                              "independent"};
    static const char* const variabilities[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
    auto info = std::make_shared<ModelInfo>();
    const std::string path = resources + "/native/variables.txt";
    std::istringstream lines(read_file(path));
    std::string raw;
    int number = 0;
    bool header = false;
    while (std::getline(lines, raw)) {
        ++number;
        if (raw.empty() || raw[0] == '#') continue;
        const std::string where = path + ", line " + std::to_string(number);
        std::istringstream in(raw);
        std::string key;
        in >> key;
        if (!header) {
            int format = 0;
            if (key != "native-variables" || !(in >> format) || format != 1)
                fail(where, "not a variable table of format 1 (native/generate.py)");
            header = true;
        } else if (key == "model") {
            in >> info->model_identifier;
        } else if (key == "guid") {
            in >> info->guid;
        } else if (key == "log-category") {
            std::string c;
            in >> c;
            info->log_categories.push_back(c);
        } else if (key == "variable") {
            VariableInfo v{};
            std::string type, causality, variability, start;
            unsigned long vr = 0;
            if (!(in >> vr >> type >> causality >> variability >> start)) fail(where, "incomplete variable");
            std::getline(in >> std::ws, v.name);
            if (v.name.empty()) fail(where, "variable without a name");
            v.vr = static_cast<fmi2ValueReference>(vr);
            v.type = parse_enum<Type>(type, types, 4, where);
            v.causality = parse_enum<Causality>(causality, causalities, 6, where);
            v.variability = parse_enum<Variability>(variability, variabilities, 5, where);
            if (start != "-") {
                char* end = nullptr;
                if (v.type == Type::Real) {
                    const std::uint64_t bits = std::strtoull(start.c_str(), &end, 16);
                    if (start.size() != 16 || *end) fail(where, v.name + ": start '" + start + "' is not 16 hex digits");
                    std::memcpy(&v.start_real, &bits, sizeof bits);
                } else if (v.type == Type::Integer) {
                    v.start_real = static_cast<double>(std::strtoll(start.c_str(), &end, 10));
                    if (*end) fail(where, v.name + ": start '" + start + "' is not an integer");
                } else if (v.type == Type::Boolean) {
                    if (start != "0" && start != "1") fail(where, v.name + ": start '" + start + "' is not 0 or 1");
                    v.start_boolean = start == "1";
                } else {
                    if (start.rfind("s:", 0) != 0 || start.size() % 2 != 0)
                        fail(where, v.name + ": start '" + start + "' is not s:<hex>");
                    for (size_t i = 2; i < start.size(); i += 2) {
                        const int hi = hex_digit(start[i]), lo = hex_digit(start[i + 1]);
                        if (hi < 0 || lo < 0) fail(where, v.name + ": start '" + start + "' is not s:<hex>");
                        v.start_string += static_cast<char>(16 * hi + lo);
                    }
                    v.has_start_string = true;
                }
            }
            info->variables.push_back(v);
        } else {
            fail(where, "unknown record '" + key + "'");
        }
    }
    if (!header) fail(path, "empty (not a variable table)");
    if (info->model_identifier != model_identifier())
        fail(path, "the table is " + info->model_identifier + "'s, this binary is " + model_identifier() + "'s");
    info->variable_count = static_cast<int>(info->variables.size());
    info->log_category_count = static_cast<int>(info->log_categories.size());
    info->robot = core::RobotTable::read(resources + "/native/robot.txt");
    return info;
}

}  // namespace native
