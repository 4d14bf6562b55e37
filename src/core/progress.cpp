#include "src/core/progress.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <unistd.h>

namespace interp::inline core {

std::string format_duration(double seconds) {
    if (seconds < 0 || seconds > 1e8) return "?";
    long s = static_cast<long>(seconds + 0.5);
    char buf[32];
    if (s >= 3600)
        std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
    else
        std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
    return buf;
}

Progress::Progress(std::string label, uint64_t total, std::string unit, double scale, bool quiet)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), scale_(scale), quiet_(quiet),
      tty_(::isatty(STDERR_FILENO) != 0), start_(Clock::now()), last_draw_(start_) {
    if (!quiet_ && tty_) draw(false);
}

Progress::~Progress() {
    if (std::uncaught_exceptions() > exceptions_) {
        // The job is failing: its error line, not a last progress line, is what the person sees.
        std::lock_guard<std::mutex> lock(mutex_);
        if (!finished_ && !quiet_ && tty_) std::fprintf(stderr, "\r\033[K"), std::fflush(stderr);
        finished_ = true;
        return;
    }
    finish();
}

void Progress::advance(uint64_t n) {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ += n;
    if (done_ > total_) done_ = total_;
    if (quiet_) return;
    auto now = Clock::now();
    int decile = total_ ? static_cast<int>(10 * done_ / total_) : 10;
    bool due = tty_ ? now - last_draw_ > std::chrono::milliseconds(100)
                    : now - start_ > std::chrono::seconds(1) &&
                          (decile != last_decile_ || now - last_draw_ > std::chrono::seconds(30));
    if (due && done_ < total_) {
        last_decile_ = decile;
        draw(false);
    }
}

uint64_t Progress::count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return done_;
}

void Progress::finish() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return;
    finished_ = true;
    if (!quiet_) draw(true);
}

void Progress::draw(bool final) {
    last_draw_ = Clock::now();
    double elapsed = std::chrono::duration<double>(last_draw_ - start_).count();
    double rate = elapsed > 0 ? done_ / elapsed : 0;
    double fraction = total_ ? static_cast<double>(done_) / total_ : 1.0;
    const double done = done_ / scale_, total = total_ / scale_;
    const int digits = scale_ == 1.0 ? 0 : 1;
    char tail[160];
    if (final)
        std::snprintf(tail, sizeof tail, "%.*f/%.*f %s in %s", digits, done, digits, total, unit_.c_str(),
                      format_duration(elapsed).c_str());
    else {
        // Per second, or per minute or hour where a second sees less than a tenth of a unit
        // (an OpenVLA-7B episode takes hours).
        double shown = rate / scale_;
        const char* per = "s";
        if (shown > 0 && shown < 0.1) shown *= 60, per = "min";
        if (shown > 0 && shown < 0.1) shown *= 60, per = "h";
        std::snprintf(tail, sizeof tail, "%.*f/%.*f %s  %.1f %s/%s  ETA %s", digits, done, digits, total, unit_.c_str(), shown,
                      unit_.c_str(), per, rate > 0 ? format_duration((total_ - done_) / rate).c_str() : "?");
    }
    if (tty_) {
        constexpr int kWidth = 30;
        int filled = static_cast<int>(fraction * kWidth);
        std::string bar(filled, '#');
        bar.append(kWidth - filled, '.');
        std::fprintf(stderr, "\r\033[K%s [%s] %3d%% %s%s", label_.c_str(), bar.c_str(),
                     static_cast<int>(fraction * 100), tail, final ? "\n" : "");
    } else {
        std::fprintf(stderr, "%s: %3d%% %s\n", label_.c_str(), static_cast<int>(fraction * 100), tail);
    }
    std::fflush(stderr);
}

UnitProgress::UnitProgress(std::string label, uint64_t units, uint64_t steps, std::string unit_name, bool quiet)
    : steps_(std::max<uint64_t>(steps, 1)),
      progress_(std::move(label), units * steps_, std::move(unit_name), static_cast<double>(steps_), quiet),
      counted_(units) {}

void UnitProgress::step(uint64_t unit, uint64_t n) {
    if (unit >= counted_.size() || n == 0) return;
    const uint64_t before = counted_[unit].fetch_add(n);
    if (before < steps_) progress_.advance(std::min(n, steps_ - before));
}

void UnitProgress::done(uint64_t unit) {
    if (unit >= counted_.size()) return;
    const uint64_t counted = std::min(counted_[unit].exchange(steps_), steps_);
    progress_.advance(steps_ - counted);
}

}  // namespace interp::core
