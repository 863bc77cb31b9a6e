#include "common/progress.h"

#include <unistd.h>

#include <cstdio>

#include "common/log.h"

namespace protofind {

Progress::Progress(std::string what, std::size_t total)
    : what_(std::move(what)), total_(total), start_(std::chrono::steady_clock::now()),
      last_draw_(start_), tty_(::isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() { Finish(); }

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Tick(std::size_t n) {
  const std::size_t done = done_.fetch_add(n) + n;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  // A terminal redraws often; a log gets a line every 10 s at most.
  if (since < (tty_ ? 0.1 : 10.0) && done < total_) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  last_draw_ = now;
  Draw(done, false);
}

void Progress::Finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (tty_ && total_ > 0) {
    Draw(done_.load(), true);
  }
}

void Progress::Draw(std::size_t done, bool final) {
  const double t = elapsed_s();
  const double rate = t > 0 ? double(done) / t : 0.0;
  const double eta = rate > 0 && total_ > done ? double(total_ - done) / rate : 0.0;
  if (tty_) {
    const int width = 30;
    const int filled = total_ ? int(width * double(done) / double(total_)) : width;
    std::fprintf(stderr, "\r%s [%-*s] %zu/%zu %.1f/s ETA %.0fs%s", what_.c_str(), width,
                 std::string(std::size_t(filled), '#').c_str(), done, total_, rate, eta,
                 final ? "\n" : "");
    std::fflush(stderr);
  } else {
    PF_LOG_INFO("{}: {}/{} done, {:.1f}/s, ETA {:.0f} s", what_, done, total_, rate, eta);
  }
}

}  // namespace protofind
