// Progress of a long job on stderr: a redrawn bar with rate and ETA on a terminal; when stderr is
// a file or pipe, a plain line every 10% (or 30 s) once the job has run for a second, so short jobs
// print only their final line; nothing when quiet. Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace interp::inline core {

class Progress {
public:
    // `total` counts make the whole job; they are shown divided by `scale` and named `unit`
    // (bytes shown as MiB: scale 1 << 20, unit "MiB").
    Progress(std::string label, uint64_t total, std::string unit, double scale = 1.0, bool quiet = false);
    ~Progress();  // finishes the line if finish() was not called
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void advance(uint64_t n = 1);
    void finish();  // prints the final line with the elapsed time

private:
    void draw(bool final);
    using Clock = std::chrono::steady_clock;
    std::string label_, unit_;
    uint64_t total_, done_ = 0;
    double scale_;
    bool quiet_, tty_, finished_ = false;
    int last_decile_ = -1;
    Clock::time_point start_, last_draw_;
    std::mutex mutex_;
};

// "1:05", "12:30:00"
std::string format_duration(double seconds);

}  // namespace interp::core
