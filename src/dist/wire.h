// The bytes of a unit's result on its way between ranks: trivially copyable values and vectors of
// them, appended in order and read back in the same order. Ranks run the same binary on the same
// kind of machine, so values travel as their in-memory bytes (bit-exact, no text round trip).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "src/core/error.h"

namespace interp::dist {

class Packer {
public:
    template <typename T>
    Packer& put(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
        return *this;
    }
    template <typename T>
    Packer& put(const std::vector<T>& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        put<uint64_t>(v.size());
        bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
        return *this;
    }
    Packer& put(const std::string& s) {
        put<uint64_t>(s.size());
        bytes_.append(s);
        return *this;
    }
    std::string take() { return std::move(bytes_); }

private:
    std::string bytes_;
};

class Unpacker {
public:
    explicit Unpacker(std::string_view bytes) : bytes_(bytes) {}
    template <typename T>
    void get(T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        std::memcpy(&v, take(sizeof v), sizeof v);
    }
    template <typename T>
    void get(std::vector<T>& v) {
        uint64_t n = 0;
        get(n);
        if (n > bytes_.size() / std::max<size_t>(1, sizeof(T))) fail("dist: a message from another rank is truncated");
        v.resize(n);
        if (n) std::memcpy(v.data(), take(n * sizeof(T)), n * sizeof(T));
    }
    void get(std::string& s) {
        uint64_t n = 0;
        get(n);
        s.assign(take(n), n);
    }
    template <typename T>
    T get() {
        T v{};
        get(v);
        return v;
    }
    bool done() const { return bytes_.empty(); }

private:
    const char* take(size_t n) {
        if (n > bytes_.size()) fail("dist: a message from another rank is truncated");
        const char* p = bytes_.data();
        bytes_.remove_prefix(n);
        return p;
    }
    std::string_view bytes_;
};

}  // namespace interp::dist
