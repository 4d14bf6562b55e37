// Files that appear whole or not at all: bytes go to a temporary beside the target, which is
// fsync'd and renamed over the target by commit(). If commit() is never reached (an error, an
// exception, a kill), the target is untouched and the temporary is removed (or, after a kill,
// left as an ignorable *.tmp-PID file).
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace interp::inline core {

class AtomicFile {
public:
    explicit AtomicFile(std::string path);  // throws Error naming the path if it cannot be created
    ~AtomicFile();                          // discards the temporary unless committed
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    void write(const void* data, size_t n);  // throws Error (disk full, I/O error)
    void write(std::string_view text) { write(text.data(), text.size()); }
    void commit();

private:
    std::string path_;
    std::string temp_path_;
    std::FILE* file_ = nullptr;
};

// Writes `content` to `path` atomically.
void write_file_atomic(const std::string& path, std::string_view content);

// A folder that appears whole or not at all: its contents are written into a temporary folder
// beside the target (path()), which commit() renames into place, replacing an existing target.
// Without commit() the temporary is removed; one a killed run of this host left (its process
// gone) is removed when the next run makes its own, while the target exists. A target that is the
// current folder or one above it is refused.
class AtomicFolder {
public:
    explicit AtomicFolder(const std::string& target);  // throws Error if the temporary cannot be made
    ~AtomicFolder();
    AtomicFolder(const AtomicFolder&) = delete;
    AtomicFolder& operator=(const AtomicFolder&) = delete;

    const std::string& path() const { return temp_; }
    void commit();

private:
    std::string target_, temp_;
    bool committed_ = false;
};

}  // namespace interp::core
