#include "src/core/json-fields.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>

#include "src/core/error.h"

namespace interp::inline core {

namespace {

// "[lo, hi]" as a person writes it, or "" when the range is everything finite.
std::string range_text(double lo, double hi) {
    if (lo <= -kAnyFinite && hi >= kAnyFinite) return "";
    if (hi >= kAnyFinite) return cat(" >= ", lo);
    if (lo <= -kAnyFinite) return cat(" <= ", hi);
    return cat(" in [", lo, ", ", hi, "]");
}

}  // namespace

JsonFields::JsonFields(const Json& j, const std::string& file, std::string at) : j_(j), file_(file), at_(std::move(at)) {
    if (!j.is_object()) wrong(at_.empty() ? "top level" : at_, "expected an object");
}

void JsonFields::wrong(const std::string& field, const std::string& what) const { fail(file_, ": ", field, ": ", what); }

const JsonFields::Json* JsonFields::find(const char* key) const {
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
}

const JsonFields::Json& JsonFields::need(const char* key) const {
    if (const Json* v = find(key)) return *v;
    wrong(name(key), "missing");
}

int64_t JsonFields::integer(const char* key) const { return as_integer(need(key), name(key)); }

int64_t JsonFields::integer(const char* key, int64_t fallback) const {
    const Json* v = find(key);
    return v ? as_integer(*v, name(key)) : fallback;
}

int64_t JsonFields::integer(const char* key, int64_t lo, int64_t hi) const {
    const int64_t n = integer(key);
    if (n < lo || n > hi) wrong(name(key), cat("expected an integer in [", lo, ", ", hi, "], got ", n));
    return n;
}

int64_t JsonFields::integer(const char* key, int64_t lo, int64_t hi, int64_t fallback) const {
    return has(key) ? integer(key, lo, hi) : fallback;
}

int64_t JsonFields::count(const char* key) const {
    const int64_t n = integer(key);
    if (n < 0) wrong(name(key), "must not be negative");
    return n;
}

double JsonFields::number(const char* key, double lo, double hi) const { return as_number(need(key), name(key), lo, hi); }

double JsonFields::number_or_null(const char* key, double lo, double hi) const {
    const Json& v = need(key);
    return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : as_number(v, name(key), lo, hi);
}

double JsonFields::number(const char* key, double lo, double hi, double fallback) const {
    const Json* v = find(key);
    return v ? as_number(*v, name(key), lo, hi) : fallback;
}

float JsonFields::real(const char* key, double lo, double hi) const { return as_float(need(key), name(key), lo, hi); }

float JsonFields::real(const char* key, double lo, double hi, float fallback) const {
    const Json* v = find(key);
    return v ? as_float(*v, name(key), lo, hi) : fallback;
}

std::vector<double> JsonFields::numbers(const char* key, double lo, double hi, bool required) const {
    std::vector<double> out;
    each(key, required, [&](const Json& v, const std::string& at) { out.push_back(as_number(v, at, lo, hi)); });
    return out;
}

std::string JsonFields::text(const char* key) const { return as_text(need(key), name(key)); }

std::string JsonFields::text(const char* key, const std::string& fallback) const {
    const Json* v = find(key);
    return v ? as_text(*v, name(key)) : fallback;
}

bool JsonFields::flag(const char* key) const {
    const Json& v = need(key);
    if (!v.is_boolean()) wrong(name(key), "expected true or false");
    return v.get<bool>();
}

bool JsonFields::flag(const char* key, bool fallback) const { return has(key) ? flag(key) : fallback; }

int64_t JsonFields::as_integer(const Json& v, const std::string& field) const {
    if (!v.is_number_integer()) wrong(field, "expected an integer");
    if (v.is_number_unsigned() && v.get<uint64_t>() > uint64_t(std::numeric_limits<int64_t>::max())) wrong(field, "out of range");
    return v.get<int64_t>();
}

double JsonFields::as_number(const Json& v, const std::string& field, double lo, double hi) const {
    if (!v.is_number()) wrong(field, cat("expected a finite number", range_text(lo, hi)));
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi)  // JSON writes infinity as null: say what was read
        wrong(field, cat("expected a finite number", range_text(lo, hi), ", got ", std::isfinite(x) ? v.dump() : x > 0 ? "infinity" : "-infinity"));
    return x;
}

float JsonFields::as_float(const Json& v, const std::string& field, double lo, double hi) const {
    return static_cast<float>(as_number(v, field, std::max(lo, -double(FLT_MAX)), std::min(hi, double(FLT_MAX))));
}

std::string JsonFields::as_text(const Json& v, const std::string& field) const {
    if (!v.is_string()) wrong(field, "expected a string");
    return v.get<std::string>();
}

}  // namespace interp::core
