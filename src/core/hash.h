// 64-bit content fingerprints (XXH3), printed as 16 hex digits. Used to tie caches, candidate
// lists and neuron sets to the exact model they were computed from.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace interp::inline core {

class Hasher {
public:
    Hasher();
    ~Hasher();
    Hasher(const Hasher&) = delete;
    Hasher& operator=(const Hasher&) = delete;

    void update(const void* data, size_t n);
    void update(std::string_view text) { update(text.data(), text.size()); }
    uint64_t digest() const;

private:
    struct State;
    std::unique_ptr<State> state_;
};

std::string hex64(uint64_t value);  // "0123456789abcdef"

// The XXH3 of a whole file's bytes (memory-mapped); throws Error naming the file if it cannot be read.
uint64_t file_hash(const std::string& path);

}  // namespace interp::core
