// One JSON object of a user's file, read field by field. Every error is one line naming the file
// and the field's path inside it, and saying what the field must be:
//
//   set.json: neurons[3].layer: expected an integer
//   eval.json: episodes[2].trace.height_m[17]: expected a finite number in [-100, 100], got 9.2e+18
//
// Numbers are finite wherever they are read (JSON has no NaN, but 1e999 parses as infinity); a
// range, where one is given, is part of the file's schema (docs/DESIGN.md, "File formats").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace interp::inline core {

class JsonFields {
public:
    using Json = nlohmann::ordered_json;

    // `at` is the object's path in the file ("" for the top level).
    JsonFields(const Json& j, const std::string& file, std::string at);

    [[noreturn]] void wrong(const std::string& field, const std::string& what) const;
    std::string name(const std::string& key) const { return at_.empty() ? key : at_ + "." + key; }
    const Json* find(const char* key) const;
    const Json& need(const char* key) const;
    bool has(const char* key) const { return find(key) != nullptr; }

    int64_t integer(const char* key) const;
    int64_t integer(const char* key, int64_t fallback) const;
    // An integer in [lo, hi].
    int64_t integer(const char* key, int64_t lo, int64_t hi) const;
    int64_t integer(const char* key, int64_t lo, int64_t hi, int64_t fallback) const;
    int64_t count(const char* key) const;  // a non-negative integer
    // A finite number in [lo, hi].
    double number(const char* key, double lo, double hi) const;
    double number(const char* key, double lo, double hi, double fallback) const;
    // A finite number in [lo, hi], or null: a value the writer found undefined (a correlation with
    // a constant series), read as NaN.
    double number_or_null(const char* key, double lo, double hi) const;
    // A finite number within a float's range, in [lo, hi].
    float real(const char* key, double lo, double hi) const;
    float real(const char* key, double lo, double hi, float fallback) const;
    // A list of finite numbers in [lo, hi] (absent: empty, unless required).
    std::vector<double> numbers(const char* key, double lo, double hi, bool required) const;
    std::string text(const char* key) const;
    std::string text(const char* key, const std::string& fallback) const;
    bool flag(const char* key) const;
    bool flag(const char* key, bool fallback) const;
    // An object field.
    JsonFields object(const char* key) const { return JsonFields(need(key), file_, name(key)); }
    // Calls fn(element, "key[i]") for each element of a list field (absent: none, unless required).
    template <typename Fn>
    void each(const char* key, bool required, Fn fn) const {
        const Json* v = required ? &need(key) : find(key);
        if (!v) return;
        if (!v->is_array()) wrong(name(key), "expected a list");
        for (size_t i = 0; i < v->size(); ++i) fn((*v)[i], name(key) + "[" + std::to_string(i) + "]");
    }
    const Json& json() const { return j_; }
    const std::string& file() const { return file_; }

    // One value already found, named `field`.
    int64_t as_integer(const Json& v, const std::string& field) const;
    double as_number(const Json& v, const std::string& field, double lo, double hi) const;
    float as_float(const Json& v, const std::string& field, double lo, double hi) const;
    std::string as_text(const Json& v, const std::string& field) const;

private:
    const Json& j_;
    std::string file_;  // a copy: a field reader may outlive the string it was named with
    std::string at_;
};

// The range of a number that may be anything finite.
inline constexpr double kAnyFinite = 1.7976931348623157e308;

}  // namespace interp::core
