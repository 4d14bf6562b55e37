// Progress of a long job on stderr: a redrawn bar with rate and ETA on a terminal; when stderr is
// a file or pipe, a plain line every 10% (or 30 s) once the job has run for a second, so short jobs
// print only their final line; nothing when quiet. Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string>
#include <vector>

namespace interp::inline core {

class Progress {
public:
    // `total` counts make the whole job; they are shown divided by `scale` and named `unit`
    // (bytes shown as MiB: scale 1 << 20, unit "MiB").
    Progress(std::string label, uint64_t total, std::string unit, double scale = 1.0, bool quiet = false);
    ~Progress();  // finishes the line if finish() was not called, or clears it when an exception unwinds
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void advance(uint64_t n = 1);
    void finish();  // prints the final line with the elapsed time
    uint64_t count() const;  // how many counts are done

private:
    void draw(bool final);
    using Clock = std::chrono::steady_clock;
    std::string label_, unit_;
    uint64_t total_, done_ = 0;
    double scale_;
    bool quiet_, tty_, finished_ = false;
    int last_decile_ = -1;
    Clock::time_point start_, last_draw_;
    int exceptions_ = std::uncaught_exceptions();  // at construction: more at destruction is a failing job
    mutable std::mutex mutex_;
};

// A job of `units` units (episodes) of at most `steps` steps each, shown in units and counted in
// steps, so that an ETA shows within the first unit (an OpenVLA-7B episode takes hours). Where a
// unit runs, step() counts its steps as they happen (n at a time); done() is called where its result arrives
// and adds the steps not counted there: those it did not take (it ended early), or all of them
// for a unit run in another process (an MPI rank). Thread-safe.
class UnitProgress {
public:
    UnitProgress(std::string label, uint64_t units, uint64_t steps, std::string unit_name, bool quiet);
    void step(uint64_t unit, uint64_t n = 1);
    void done(uint64_t unit);
    void finish() { progress_.finish(); }
    uint64_t steps_counted() const { return progress_.count(); }

private:
    uint64_t steps_;  // per unit, at least 1
    Progress progress_;
    std::vector<std::atomic<uint64_t>> counted_;
};

// "1:05", "12:30:00"
std::string format_duration(double seconds);

}  // namespace interp::core
