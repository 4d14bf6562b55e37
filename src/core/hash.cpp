#include "src/core/hash.h"

#include <cstdio>

#include <xxhash.h>

#include "src/core/mapped-file.h"

namespace interp::inline core {

struct Hasher::State {
    XXH3_state_t* xxh = XXH3_createState();
    ~State() { XXH3_freeState(xxh); }
};

Hasher::Hasher() : state_(std::make_unique<State>()) { XXH3_64bits_reset(state_->xxh); }
Hasher::~Hasher() = default;

void Hasher::update(const void* data, size_t n) { XXH3_64bits_update(state_->xxh, data, n); }
uint64_t Hasher::digest() const { return XXH3_64bits_digest(state_->xxh); }

std::string hex64(uint64_t value) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(value));
    return buf;
}

uint64_t file_hash(const std::string& path) {
    const MappedFile f(path);
    Hasher h;
    h.update(f.data(), f.size());
    return h.digest();
}

}  // namespace interp::core
