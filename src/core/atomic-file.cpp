#include "src/core/atomic-file.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>
#include <signal.h>
#include <unistd.h>

#include "src/core/error.h"

namespace interp::inline core {

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
    temp_path_ = cat(path_, ".tmp-", ::getpid());
    file_ = std::fopen(temp_path_.c_str(), "wb");
    if (!file_) fail(path_, ": cannot create: ", std::strerror(errno));
}

AtomicFile::~AtomicFile() {
    if (file_) {
        std::fclose(file_);
        std::remove(temp_path_.c_str());
    }
}

void AtomicFile::write(const void* data, size_t n) {
    if (n && std::fwrite(data, 1, n, file_) != n) fail(path_, ": write failed: ", std::strerror(errno));
}

void AtomicFile::commit() {
    if (std::fflush(file_) != 0 || ::fsync(::fileno(file_)) != 0)
        fail(path_, ": write failed: ", std::strerror(errno));
    std::FILE* f = file_;
    file_ = nullptr;
    if (std::fclose(f) != 0) {
        std::remove(temp_path_.c_str());
        fail(path_, ": write failed: ", std::strerror(errno));
    }
    if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
        int err = errno;
        std::remove(temp_path_.c_str());
        fail(path_, ": cannot rename temporary into place: ", std::strerror(err));
    }
}

void write_file_atomic(const std::string& path, std::string_view content) {
    AtomicFile out(path);
    out.write(content);
    out.commit();
}

namespace {

std::string host_name() {
    char name[256] = {};
    if (::gethostname(name, sizeof name - 1) != 0) return "host";
    return name;
}

}  // namespace

AtomicFolder::AtomicFolder(const std::string& target) {
    namespace fs = std::filesystem;
    fs::path out = fs::absolute(target).lexically_normal();
    if (out.filename().empty()) out = out.parent_path();  // "report/" is the folder report
    // Replacing the folder one stands in (".", "..", "/") would move it away and delete it.
    std::error_code ec;
    const fs::path here = fs::current_path(ec).lexically_normal();
    const fs::path inside = here.lexically_relative(out);
    if (out == out.root_path() || out.filename() == "." || out.filename() == ".." || (!inside.empty() && *inside.begin() != ".."))
        fail(target, ": is the current folder or one above it: give a folder of its own to write");
    target_ = out.string();
    // The temporary names its host and process, so that a run can tell its own host's dead ones.
    const std::string prefix = cat(".", out.filename().string(), ".tmp-", host_name(), "-");
    temp_ = (out.parent_path() / cat(prefix, ::getpid())).string();
    // A killed run's temporary (a process of this host that is gone) is removed: a folder of frames
    // is not small. Only while the target exists: a run killed between commit()'s two renames leaves
    // the new folder and the old one as temporaries, and the target missing.
    if (fs::is_directory(out, ec)) {
        std::vector<fs::path> stale;
        for (const fs::directory_entry& e : fs::directory_iterator(out.parent_path(), ec)) {
            const std::string name = e.path().filename().string();
            std::string digits = name.rfind(prefix, 0) == 0 ? name.substr(prefix.size()) : "";
            if (digits.ends_with(".old")) digits.resize(digits.size() - 4);
            if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
            if (::kill(static_cast<pid_t>(std::stol(digits)), 0) != 0 && errno == ESRCH) stale.push_back(e.path());
        }
        for (const fs::path& p : stale) fs::remove_all(p, ec);
    }
    ec.clear();
    fs::remove_all(temp_, ec);
    fs::create_directories(temp_, ec);
    if (ec) fail(target, ": cannot create a folder beside it: ", ec.message());
}

AtomicFolder::~AtomicFolder() {
    if (committed_) return;
    std::error_code ec;
    std::filesystem::remove_all(temp_, ec);
}

void AtomicFolder::commit() {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::exists(target_)) {
        // Move the old folder aside first, so that a failure leaves one of the two in place.
        const std::string old = temp_ + ".old";
        fs::rename(target_, old, ec);
        if (ec) fail(target_, ": cannot replace it: ", ec.message());
        fs::rename(temp_, target_, ec);
        if (ec) fail(target_, ": cannot move the new folder into place: ", ec.message());
        fs::remove_all(old, ec);
    } else {
        fs::rename(temp_, target_, ec);
        if (ec) fail(target_, ": cannot move the new folder into place: ", ec.message());
    }
    committed_ = true;
}

}  // namespace interp::core
