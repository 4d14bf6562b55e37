// Errors that reach a person. Library code throws interp::Error with a message that names the
// file and the thing that is wrong ("path: tensor 'x': data_offsets past end of file"); the CLI
// prints it as one line on stderr and exits non-zero. Programmer errors use assert instead.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace interp::inline core {

class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Concatenates its arguments with operator<< (GCC 12 has no <format>).
template <typename... Args>
std::string cat(Args&&... args) {
    std::ostringstream out;
    (out << ... << std::forward<Args>(args));
    return out.str();
}

template <typename... Args>
[[noreturn]] void fail(Args&&... args) {
    throw Error(cat(std::forward<Args>(args)...));
}

// Prints "interp: warning: <message>" on stderr, unless warnings are off.
void warn(const std::string& message);
// Turns warnings on or off for the whole process (under MPI only rank 0 shows them: one copy each).
void show_warnings(bool shown);

}  // namespace interp::core
