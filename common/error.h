#pragma once
// One error type for the whole project. Library code throws it; only a command's main turns it
// into a message and an exit code (common/cli.cpp).
#include <stdexcept>
#include <string>

namespace protofind {

// Distinct exit codes so that scripts (and Slurm) can tell failures apart.
enum class ExitCode : int {
  kOk = 0,
  kInternal = 1,   // a bug: an invariant of ours broke
  kUsage = 2,      // a flag or option value is wrong
  kBadInput = 3,   // an input file is missing, unreadable, corrupt or out of limits
  kOutput = 4,     // an output could not be written
  kNetwork = 5,    // a model server could not be reached or answered badly
  kNothingFound = 6,  // a query found nothing to work on (only where a command cannot go on)
  kInterrupted = 7,   // stopped by SIGTERM / SIGINT; finished work is kept, the same command resumes
};

class Error : public std::runtime_error {
 public:
  Error(ExitCode code, const std::string& message) : std::runtime_error(message), code_(code) {}
  ExitCode code() const { return code_; }

 private:
  ExitCode code_;
};

// Short constructors that read well at the throw site.
inline Error UsageError(const std::string& m) { return Error(ExitCode::kUsage, m); }
inline Error InputError(const std::string& m) { return Error(ExitCode::kBadInput, m); }
inline Error OutputError(const std::string& m) { return Error(ExitCode::kOutput, m); }
inline Error NetworkError(const std::string& m) { return Error(ExitCode::kNetwork, m); }

}  // namespace protofind
