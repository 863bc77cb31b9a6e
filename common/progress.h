#pragma once
// Progress of long work: a bar when stderr is a terminal, plain lines with rate and ETA in a log.
// Safe to Tick() from several threads.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace protofind {

class Progress {
 public:
  Progress(std::string what, std::size_t total);
  ~Progress();
  void Tick(std::size_t n = 1);
  // Ends the bar; the caller logs its own one-line summary.
  void Finish();
  double elapsed_s() const;

 private:
  void Draw(std::size_t done, bool final);
  std::string what_;
  std::size_t total_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
  bool tty_;
  bool finished_ = false;
};

}  // namespace protofind
