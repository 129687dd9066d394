// Python's float semantics where the port needs them to give the same bits or the same text.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace core {

// Python's `x ** y` on floats calls the C library's pow (CPython float_pow). g++ rewrites
// std::pow(x, 2.0) into x * x, which differs from glibc's pow by one rounding unit on a few
// arguments; calling through a volatile pointer keeps the library call, and so the twin's bits.
inline double py_pow(double x, double y) {
    static double (*volatile const libm_pow)(double, double) = static_cast<double (*)(double, double)>(&::pow);
    return libm_pow(x, y);
}

// repr(float): the shortest digits that round-trip, in Python's layout (1e-05, 100.0, nan).
inline std::string py_repr(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    if (v == 0) return std::signbit(v) ? "-0.0" : "0.0";
    char buf[40];
    int digits = 1;
    for (; digits <= 17; ++digits) {
        std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
        if (std::strtod(buf, nullptr) == v) break;
    }
    // buf = [-]d.ddde[+-]xx: split mantissa digits and decimal exponent
    std::string s(buf), mant, sign;
    std::size_t e = s.find('e');
    int exp10 = std::atoi(s.c_str() + e + 1);
    for (std::size_t i = 0; i < e; ++i) {
        if (s[i] == '-') sign = "-";
        else if (s[i] != '.') mant += s[i];
    }
    while (mant.size() > 1 && mant.back() == '0') mant.pop_back();
    std::string out;
    if (exp10 < -4 || exp10 >= 16) {
        out = mant.substr(0, 1);
        if (mant.size() > 1) out += "." + mant.substr(1);
        char ebuf[16];
        std::snprintf(ebuf, sizeof ebuf, "e%c%02d", exp10 < 0 ? '-' : '+', std::abs(exp10));
        out += ebuf;
    } else if (exp10 < 0) {
        out = "0." + std::string(-exp10 - 1, '0') + mant;
    } else {
        int point = exp10 + 1;
        if (static_cast<int>(mant.size()) <= point) {
            out = mant + std::string(point - mant.size(), '0') + ".0";
        } else {
            out = mant.substr(0, point) + "." + mant.substr(point);
        }
    }
    return sign + out;
}

// f"{v:.{precision}g}"
inline std::string py_g(double v, int precision) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    return buf;
}

}  // namespace core
