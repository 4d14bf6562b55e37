// A read-only memory map of a whole file. Weights are read through these views and never copied
// whole; the OS pages them in on demand and can drop them under memory pressure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace interp::inline core {

class MappedFile {
public:
    MappedFile() = default;
    // Maps `path` read-only; throws Error naming the path when it cannot be opened or mapped.
    explicit MappedFile(const std::string& path);
    ~MappedFile();
    MappedFile(MappedFile&& other) noexcept;
    MappedFile& operator=(MappedFile&& other) noexcept;
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;

    const uint8_t* data() const { return data_; }
    size_t size() const { return size_; }
    const std::string& path() const { return path_; }

private:
    void release();
    std::string path_;
    const uint8_t* data_ = nullptr;
    size_t size_ = 0;
};

// Tells the kernel the mapped bytes [data, data + n) will not be read again soon, so their pages
// leave this process's resident set (they stay in the page cache and fault back in if touched).
// Long passes over a model call it on each weight they finish, keeping peak RSS to the working set.
void release_pages(const void* data, size_t n);

}  // namespace interp::core
