#pragma once
// The shared command dispatcher of `protofind` and `match-online`. Each command is a function
// taking typed options and returning a summary; this file holds the one place where errors turn
// into a message on stderr and an exit code.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace protofind {

struct Command {
  std::string name;
  std::string summary;
  // Declares the command's options on `app` (bound to an options struct the closure owns) and
  // returns what to run once parsing succeeded. The runner returns the exit code (0 on success).
  std::function<std::function<int()>(CLI::App& app)> setup;
};

// Parses argv, runs the chosen command, and maps errors to exit codes (common/error.h).
// With `commands.size() == 1` and `single = true` the program is that one command (no subcommand
// word), as match-online is.
int RunCommandLine(const std::string& program, const std::string& description,
                   const std::vector<Command>& commands, int argc, char** argv,
                   bool single = false);

// A CLI11 validator for "must be in [lo, hi]" that names the rule in its message.
CLI::Validator InRange(double lo, double hi);

}  // namespace protofind
