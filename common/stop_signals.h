#pragma once
// A clean stop on SIGTERM (Slurm's time limit, scancel, a robot supervisor) and SIGINT (Ctrl-C):
// while a StopSignals lives, either signal only sets StopRequested(); long loops check it and end
// after the piece of work in progress. The previous handlers come back afterwards.
#include <atomic>
#include <csignal>

namespace protofind {

std::atomic<bool>& StopRequested();

class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_term_ {}, old_int_ {};
};

}  // namespace protofind
